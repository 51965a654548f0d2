/*
 * cliplab_objective.h -- the clip-objective plugin ABI of cliplab, version 1.0.
 *
 * This header is the normative contract between the cliplab host (the trainer
 * and its tools) and a clip-objective plugin. A plugin is a shared library
 * (.so) that exports ONE C symbol:
 *
 *     const cliplab_objective *cliplab_objective_entry(void);
 *
 * (its prototype is declared below, so the compiler checks a plugin's
 * definition) which returns a pointer to a `static const cliplab_objective` (the
 * descriptor). The descriptor names the objective, lists its parameters and
 * points to `eval`, which computes the per-sample surrogate L(r, A) (a quantity
 * the trainer MAXIMISES; the training loss is -mean(L)) and dL/dr.
 *
 * The ABI is indifferent to the action space. The host computes each
 * sample's likelihood ratio r = exp(log pi_new(a|s) - log pi_old(a|s))
 * itself, from a categorical policy over discrete actions or from a
 * diagonal Gaussian over continuous ones (the log-density of the sampled,
 * unclipped action, summed over its dimensions), and passes only r and the
 * advantage A. The same plugin binary serves both; nothing in it may assume
 * r's distribution (a Gaussian's ratios spread wider than a softmax's).
 *
 * A minimal plugin (PPO's clip, one parameter) looks like this:
 *
 *     #include "cliplab_objective.h"
 *
 *     static const cliplab_param_desc PARAMS[] = {
 *         { "eps", "clip range", 0.2, 0.0, 1.0,
 *           CLIPLAB_PARAM_MIN_EXCLUSIVE | CLIPLAB_PARAM_MAX_EXCLUSIVE, 0 },
 *     };
 *     static int32_t eval(const cliplab_eval_args *a) {
 *         if (a == NULL || a->struct_size < CLIPLAB_EVAL_ARGS_V1_SIZE ||
 *             a->n_params != 1) return CLIPLAB_STATUS_INVALID_ARGUMENT;
 *         ... for i in 0..n: write a->loss[i], a->dloss_dratio[i] and,
 *             when a->active_clip != NULL, a->active_clip[i] ...
 *         return CLIPLAB_STATUS_OK;
 *     }
 *     static const cliplab_objective DESCRIPTOR = {
 *         CLIPLAB_ABI_MAJOR, CLIPLAB_ABI_MINOR, sizeof(cliplab_objective),
 *         sizeof(cliplab_param_desc), "ppo", "1.0.0", "PPO's clipped surrogate",
 *         PARAMS, 1, eval,
 *     };
 *     CLIPLAB_EXPORT const cliplab_objective *cliplab_objective_entry(void) {
 *         return &DESCRIPTOR;
 *     }
 *
 * Build it with `cc -O2 -shared -fPIC -I abi/include my.c -o libmy.so -lm` and
 * check it with `host objective check ./libmy.so` before training with it
 * (`--verbose` lists every problem, not only the first few). The check calls
 * eval with these parameter sets, which it prints: the defaults; each
 * parameter at each end of its declared range (an inclusive end as declared,
 * an exclusive end moved inside by 1e-6 of the range: eps in (0, 1) is
 * probed at 0.000001 and 0.999999), the others at their defaults; all at
 * their low ends; all at their high ends. A plugin must be finite and right
 * over that whole range. dL/dr is compared with Richardson-extrapolated
 * central differences of L, to within their own error estimate (truncation
 * plus the f32 rounding of L), so a steep smooth objective passes wherever
 * its dL/dr is right; points next to a change of active_clip are skipped.
 * plugins/dualclip_c/dualclip.c is a complete plugin written against this
 * header alone.
 *
 * ---------------------------------------------------------------------------
 * RULES (a plugin that breaks one of them is not conforming)
 *
 * Ownership. The host owns every buffer passed to `eval`. The plugin allocates
 * nothing the host must free and returns only pointers to its own immutable
 * statics. All strings (name, version, description, parameter names and help)
 * are NUL-terminated UTF-8, owned by the plugin and valid forever.
 *
 * Lifetime. The host never unloads a plugin (dlclose is never called), so the
 * descriptor and everything it points to may be plain statics.
 *
 * Threads. `eval` is reentrant: the host may call it from several threads at
 * once, on different buffers. A plugin keeps no global mutable state (no
 * caches, no counters, no errno-style globals); the same inputs always give
 * bit-identical outputs.
 *
 * Errors. `eval` never aborts, exits or throws/unwinds across the boundary
 * (a Rust plugin catches panics and returns CLIPLAB_STATUS_PANIC). On failure
 * it returns a non-zero status and, when error_message != NULL, writes a
 * NUL-terminated UTF-8 message of at most error_message_capacity bytes
 * (including the NUL) into error_message.
 *
 * Outputs. On CLIPLAB_STATUS_OK every element loss[i] and dloss_dratio[i] for
 * i < n is written and finite, and when active_clip != NULL every
 * active_clip[i] is 0 or 1. The host pre-fills the outputs with NaN and rejects
 * any output that is left unwritten or non-finite.
 *
 * Parameters. The host passes params[j] in the order of the descriptor's
 * `params` table, always n_params = the descriptor's n_params values, each
 * finite and inside its declared range. The plugin checks this anyway and
 * returns CLIPLAB_STATUS_INVALID_ARGUMENT when it does not hold (the
 * conformance check `host objective check` tests that it does).
 *
 * Versioning. CLIPLAB_ABI_MAJOR changes only with a breaking change; the host
 * loads a plugin only when cliplab_abi_version_is_compatible() (below) says so
 * for the plugin's abi_major and abi_minor. Minor versions only
 * APPEND fields to the end of a struct, never reorder, resize or remove one.
 * Each versioned struct carries its own size (`struct_size`, and
 * `param_desc_size` for the elements of the parameter table), set by whoever
 * fills it in, and the reader checks that size before reading a field that a
 * later minor version appended. Reserved fields are written as 0 and ignored.
 *
 * ---------------------------------------------------------------------------
 * CONVENTIONS of cliplab's built-in objectives (the trainer relies only on the
 * rules above; these keep the built-ins consistent, see the plugins' docs):
 *   - r = pi_new(a|s) / pi_old(a|s), A = advantage.
 *   - A == 0 gives L = 0 and dL/dr = 0.
 *   - Clip borders are compared in float: the clipping branch for A > 0 is
 *     taken when r > (float)(1 + eps), for A < 0 when r < (float)(1 - eps);
 *     at the border itself the inner branch (and its derivative) holds.
 *   - active_clip[i] = 1 exactly where the clipping branch, not the unclipped
 *     term, sets L.
 */
#ifndef CLIPLAB_OBJECTIVE_H
#define CLIPLAB_OBJECTIVE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ABI version of this header. */
#define CLIPLAB_ABI_MAJOR 1u
#define CLIPLAB_ABI_MINOR 0u

/* The one symbol a plugin exports (type: cliplab_objective_entry_fn). */
#define CLIPLAB_OBJECTIVE_ENTRY_SYMBOL "cliplab_objective_entry"

#if defined(_WIN32)
#define CLIPLAB_EXPORT __declspec(dllexport)
#else
#define CLIPLAB_EXPORT __attribute__((visibility("default")))
#endif

/* Status codes returned by eval. Any other value is treated as an error. */
typedef int32_t cliplab_status;
#define CLIPLAB_STATUS_OK 0               /* all outputs written and finite */
#define CLIPLAB_STATUS_INVALID_ARGUMENT 1 /* bad n, pointer, size or param */
#define CLIPLAB_STATUS_NUMERIC_ERROR 2    /* could not produce finite output */
#define CLIPLAB_STATUS_PANIC 3            /* the plugin's code panicked/threw */
#define CLIPLAB_STATUS_INTERNAL 4         /* any other failure in the plugin */

/* Bits of cliplab_param_desc.flags. Without a flag a bound is inclusive. */
#define CLIPLAB_PARAM_MIN_EXCLUSIVE 1u /* value must be > min (not >= min) */
#define CLIPLAB_PARAM_MAX_EXCLUSIVE 2u /* value must be < max (not <= max) */

/*
 * One tunable parameter. min, default_value and max are finite with
 * min <= default_value <= max, and default_value lies inside the range that
 * the flags describe. Names are unique within a plugin and are what users
 * type on the command line (`--param eps=0.1`): use [a-z0-9_] only.
 */
typedef struct cliplab_param_desc {
    const char *name;     /* NUL-terminated UTF-8, e.g. "eps" */
    const char *help;     /* NUL-terminated UTF-8 one-line description */
    double default_value; /* the paper's default */
    double min;           /* lower bound, see CLIPLAB_PARAM_MIN_EXCLUSIVE */
    double max;           /* upper bound, see CLIPLAB_PARAM_MAX_EXCLUSIVE */
    uint32_t flags;       /* CLIPLAB_PARAM_* bits; unknown bits must be 0 */
    uint32_t reserved;    /* 0 */
    /* minor versions may append fields here; see param_desc_size */
} cliplab_param_desc;

/*
 * Arguments of one eval call, filled in by the host. The struct is passed by
 * pointer so that later minor versions can append fields; the plugin reads an
 * appended field only when struct_size says it is present.
 *
 * The arrays ratio, advantage, loss and dloss_dratio hold n elements and
 * active_clip (when not NULL) n bytes; params holds n_params values. When
 * n == 0 the array pointers may be NULL. Input and output arrays do not
 * overlap.
 */
typedef struct cliplab_eval_args {
    uint32_t struct_size;   /* sizeof(cliplab_eval_args) as the host built it */
    uint32_t reserved;      /* 0 */
    size_t n;               /* number of samples */
    const float *ratio;     /* [n] r_i = pi_new / pi_old, > 0 in practice */
    const float *advantage; /* [n] A_i, any sign, may be 0 */
    const double *params;   /* [n_params] in the order of the descriptor */
    size_t n_params;        /* = the descriptor's n_params */
    float *loss;            /* [n] out: L(r_i, A_i), the surrogate to maximise */
    float *dloss_dratio;    /* [n] out: dL/dr at (r_i, A_i) */
    uint8_t *active_clip;   /* [n] out, may be NULL: 1 where the clip sets L */
    char *error_message;    /* out, may be NULL: message on failure */
    size_t error_message_capacity; /* bytes available in error_message */
    /* minor versions may append fields here */
} cliplab_eval_args;

/* Computes all n samples; returns a CLIPLAB_STATUS_* code. Reentrant. */
typedef cliplab_status (*cliplab_eval_fn)(const cliplab_eval_args *args);

/*
 * The plugin's descriptor. The first three fields are fixed forever in every
 * major version, so that a host can read them before anything else: it checks
 * abi_major first, then that struct_size is at least the size it needs.
 */
typedef struct cliplab_objective {
    uint32_t abi_major;       /* CLIPLAB_ABI_MAJOR the plugin was built with */
    uint32_t abi_minor;       /* CLIPLAB_ABI_MINOR the plugin was built with */
    size_t struct_size;       /* sizeof(cliplab_objective) in the plugin */
    size_t param_desc_size;   /* sizeof(cliplab_param_desc): stride of params */
    const char *name;         /* NUL-terminated UTF-8 short name, e.g. "alr" */
    const char *version;      /* NUL-terminated UTF-8 version, e.g. "1.0.0" */
    const char *description;  /* NUL-terminated UTF-8, one or more sentences */
    const cliplab_param_desc *params; /* n_params entries; NULL if none */
    size_t n_params;
    cliplab_eval_fn eval;     /* never NULL */
    /* minor versions may append fields here; see struct_size */
} cliplab_objective;

/* The sizes of the 1.0 structs: a reader needs at least this much. */
#define CLIPLAB_OBJECTIVE_V1_SIZE \
    (offsetof(cliplab_objective, eval) + sizeof(cliplab_eval_fn))
#define CLIPLAB_PARAM_DESC_V1_SIZE \
    (offsetof(cliplab_param_desc, reserved) + sizeof(uint32_t))
#define CLIPLAB_EVAL_ARGS_V1_SIZE \
    (offsetof(cliplab_eval_args, error_message_capacity) + sizeof(size_t))

/* Type of the exported entry symbol. Returns a pointer to a static. */
typedef const cliplab_objective *(*cliplab_objective_entry_fn)(void);

/*
 * The entry point every plugin defines (and the host looks up by name,
 * CLIPLAB_OBJECTIVE_ENTRY_SYMBOL). Declared here so that the C compiler
 * checks a plugin's definition against this prototype: define it as
 *
 *     CLIPLAB_EXPORT const cliplab_objective *cliplab_objective_entry(void) {
 *         return &DESCRIPTOR;
 *     }
 */
CLIPLAB_EXPORT const cliplab_objective *cliplab_objective_entry(void);

/*
 * Whether a host built with this header can use a plugin whose descriptor
 * reports abi_major.abi_minor. This function is the versioning rule; the
 * host's loader applies the same rule (abi::ffi::abi_version_is_compatible,
 * tied to this function by abi/tests/version_compat.rs).
 *
 * Only the major version decides. Within one major version the minor version
 * never makes a plugin unusable: a newer plugin's structs only append fields
 * the host does not read, and for an older plugin the host checks struct_size
 * before reading a field that a later minor version appended.
 */
static inline bool cliplab_abi_version_is_compatible(uint32_t abi_major, uint32_t abi_minor) {
    (void)abi_minor;
    return abi_major == CLIPLAB_ABI_MAJOR;
}

#ifdef __cplusplus
}
#endif

#endif /* CLIPLAB_OBJECTIVE_H */
