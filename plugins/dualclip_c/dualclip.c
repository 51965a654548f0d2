/*
 * Dual-clip PPO (Ye et al., "Mastering Complex Control in MOBA Games with Deep
 * Reinforcement Learning", AAAI 2020) as a cliplab objective plugin, written in
 * plain C against abi/include/cliplab_objective.h alone.
 *
 *   A >= 0:  L = min(r A, clip(r, 1-e, 1+e) A)                 (PPO)
 *   A <  0:  L = max(min(r A, clip(r, 1-e, 1+e) A), c A)       (dual clip)
 *
 * Closed form (borders compared in float, inner branch on the closed range):
 *   A == 0                ->  L = 0,           dL/dr = 0
 *   A > 0 and r > 1 + e   ->  L = (1 + e) A,   dL/dr = 0   (active clip)
 *   A < 0 and r < 1 - e   ->  L = (1 - e) A,   dL/dr = 0   (active clip)
 *   A < 0 and r > c       ->  L = c A,         dL/dr = 0   (active clip)
 *   otherwise             ->  L = r A,         dL/dr = A
 *
 * Parameters: eps in (0, 1), default 0.2; dual_clip = c in (1, 10], default 3.
 *
 * Standalone build: cc -O2 -shared -fPIC -I abi/include dualclip.c -o libdualclip.so
 * (the workspace build compiles this same file into target/release/libdualclip.so).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cliplab_objective.h"

#define N_PARAMS 2

static const cliplab_param_desc PARAMS[N_PARAMS] = {
    {"eps", "clip range e: the ratio is clipped outside [1 - e, 1 + e]", 0.2, 0.0, 1.0,
     CLIPLAB_PARAM_MIN_EXCLUSIVE | CLIPLAB_PARAM_MAX_EXCLUSIVE, 0},
    {"dual_clip", "dual-clip bound c: for A < 0, L is never below c A", 3.0, 1.0, 10.0,
     CLIPLAB_PARAM_MIN_EXCLUSIVE, 0},
};

static int param_ok(const cliplab_param_desc *d, double v) {
    if (!isfinite(v)) return 0;
    if ((d->flags & CLIPLAB_PARAM_MIN_EXCLUSIVE) ? !(v > d->min) : !(v >= d->min)) return 0;
    if ((d->flags & CLIPLAB_PARAM_MAX_EXCLUSIVE) ? !(v < d->max) : !(v <= d->max)) return 0;
    return 1;
}

static cliplab_status fail(const cliplab_eval_args *a, cliplab_status status, const char *msg) {
    if (a != NULL && a->struct_size >= CLIPLAB_EVAL_ARGS_V1_SIZE && a->error_message != NULL &&
        a->error_message_capacity > 0) {
        snprintf(a->error_message, a->error_message_capacity, "%s", msg);
    }
    return status;
}

static cliplab_status eval(const cliplab_eval_args *a) {
    if (a == NULL) return CLIPLAB_STATUS_INVALID_ARGUMENT;
    if (a->struct_size < CLIPLAB_EVAL_ARGS_V1_SIZE)
        return CLIPLAB_STATUS_INVALID_ARGUMENT; /* cannot even read the message buffer */
    if (a->n_params != N_PARAMS || a->params == NULL)
        return fail(a, CLIPLAB_STATUS_INVALID_ARGUMENT, "dualclip takes 2 parameters: eps, dual_clip");
    for (size_t j = 0; j < N_PARAMS; j++) {
        if (!param_ok(&PARAMS[j], a->params[j])) {
            char msg[160];
            snprintf(msg, sizeof msg, "parameter %s = %g is outside its range", PARAMS[j].name,
                     a->params[j]);
            return fail(a, CLIPLAB_STATUS_INVALID_ARGUMENT, msg);
        }
    }
    if (a->n > 0 && (a->ratio == NULL || a->advantage == NULL || a->loss == NULL ||
                     a->dloss_dratio == NULL))
        return fail(a, CLIPLAB_STATUS_INVALID_ARGUMENT, "an array pointer is NULL but n > 0");

    const double eps = a->params[0];
    const double c = a->params[1];
    const float lo = (float)(1.0 - eps), hi = (float)(1.0 + eps), cf = (float)c;
    for (size_t i = 0; i < a->n; i++) {
        const float r = a->ratio[i];
        const double adv = (double)a->advantage[i];
        double value, slope;
        int active = 1;
        if (adv == 0.0) {
            value = 0.0, slope = 0.0, active = 0;
        } else if (adv > 0.0 && r > hi) {
            value = 1.0 + eps, slope = 0.0;
        } else if (adv < 0.0 && r < lo) {
            value = 1.0 - eps, slope = 0.0;
        } else if (adv < 0.0 && r > cf) {
            value = c, slope = 0.0;
        } else {
            value = (double)r, slope = 1.0, active = 0;
        }
        a->loss[i] = (float)(adv * value);
        a->dloss_dratio[i] = (float)(adv * slope);
        if (a->active_clip != NULL) a->active_clip[i] = (uint8_t)active;
    }
    return CLIPLAB_STATUS_OK;
}

static const cliplab_objective DESCRIPTOR = {
    CLIPLAB_ABI_MAJOR,
    CLIPLAB_ABI_MINOR,
    sizeof(cliplab_objective),
    sizeof(cliplab_param_desc),
    "dualclip",
    "1.0.0",
    "Dual-clip PPO (Ye et al. 2020), written in C: PPO's clip, and for A < 0 the "
    "surrogate is never below c A. Parameters: eps, dual_clip.",
    PARAMS,
    N_PARAMS,
    eval,
};

CLIPLAB_EXPORT const cliplab_objective *cliplab_objective_entry(void) { return &DESCRIPTOR; }
