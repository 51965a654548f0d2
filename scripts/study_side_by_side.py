#!/usr/bin/env python3
"""The two paper studies side by side, from their committed report.json files.

docs/study-paper.md holds this script's output between the markers
`<!-- side-by-side:begin -->` and `<!-- side-by-side:end -->`, so that no
figure in the write-up can drift from the data: `--check` fails when the
block differs from what the reports give now (a test runs it), `--write`
puts the fresh block in.

    python3 scripts/study_side_by_side.py              # print the block
    python3 scripts/study_side_by_side.py --write docs/study-paper.md
    python3 scripts/study_side_by_side.py --check docs/study-paper.md

Inputs (all committed): docs/results/paper/report.{json,md} (the first
study: paper-mlp, five seeds), docs/results/paper-faithful/report.{json,md}
(paper-faithful-mlp, ten seeds, floors), docs/results/paper-faithful-entropy/
report.json (the entropy ablation, c2 = 0.01; its section is left out while
it is absent) and docs/spec/paper-results.md (the paper's single runs).
"""
import json
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BEGIN, END = "<!-- side-by-side:begin -->", "<!-- side-by-side:end -->"

FIRST = "docs/results/paper"
FAITHFUL = "docs/results/paper-faithful"
ENTROPY = "docs/results/paper-faithful-entropy"

TABLES = [
    ("Tables 2-3: the five systems, e = 0.2", ["ppo", "rb", "ppos", "mp2all", "alr"]),
    ("Tables 4-5: the hybrids beside their parents", ["ppo", "ppo_alr", "rb", "rb_alr"]),
    (
        "Tables 6-7: the clip range e",
        ["alr-eps0.05", "alr", "alr-eps0.5", "ppos-eps0.05", "ppos", "ppos-eps0.5",
         "ppo-eps0.05", "ppo", "ppo-eps0.5"],
    ),
    ("Floors: what no learning gives", ["random", "untrained"]),
]

# The paper's rows in docs/spec/paper-results.md, by the first study's row names.
PAPER_LABELS = {
    "MAPPO": "ppo", "MAPPO-RB": "rb", "MAPPOS": "ppos", "MP-MAPPO": "mp2all",
    "MAPPO-ALR": "alr", "MAPPO + ALR": "ppo_alr", "MAPPO-RB + ALR": "rb_alr",
    "MAPPO-ALR, e = 0.05": "alr-eps0.05", "MAPPO-ALR, e = 0.5": "alr-eps0.5",
    "MAPPOS, e = 0.5": "ppos-eps0.5",
}

METRICS = {
    "WholeSuccess": "whole-run success",
    "WholeReturn": "whole-run return",
    "LastSuccess": "last-100 success",
    "Auc": "success AUC",
    "LateClipFraction": "late clip fraction",
}


def load(path):
    with open(os.path.join(ROOT, path), encoding="utf-8") as f:
        return json.load(f)


def paper_success():
    """{(row, pistons): success} from the paper's table of single runs."""
    out = {}
    with open(os.path.join(ROOT, "docs/spec/paper-results.md"), encoding="utf-8") as f:
        for line in f:
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if len(cells) != 3 or cells[0] not in PAPER_LABELS:
                continue
            row = PAPER_LABELS[cells[0]]
            for pistons, cell in zip((15, 20), cells[1:]):
                out[(row, pistons)] = float(cell.split("/")[2])
    return out


def rows_by_name(report):
    """{(row name, pistons): row} of a report.json."""
    return {
        (row["variant"]["row"]["name"], p["n_pistons"]): row
        for p in report["pistons"]
        for row in p["rows"]
    }


def late_entropy(row):
    values = [s["late_entropy"] for s in row["seeds"] if s.get("late_entropy") is not None]
    return sum(values) / len(values) if values else None


def ci(interval, digits=3):
    e, lo, hi = interval["estimate"], interval["lo"], interval["hi"]
    return f"{e:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def detectable(report_md):
    """{pistons: (seeds, sd, difference)} from a report.md's power lines."""
    pattern = re.compile(
        r"- (\d+) pistons: (\d+) seeds per row, pooled seed SD of the whole-run success "
        r"([0-9.]+): a difference of ([0-9.]+)"
    )
    with open(os.path.join(ROOT, report_md), encoding="utf-8") as f:
        return {
            int(m[1]): (int(m[2]), m[3], m[4]) for m in pattern.finditer(f.read())
        }


def success_tables(first, faithful, paper, labels):
    out = []
    for title, names in TABLES:
        out += [f"#### {title}", ""]
        out.append(
            "| row | 15: paper | 15: first study | 15: faithful | "
            "20: paper | 20: first study | 20: faithful |"
        )
        out.append("|---|---|---|---|---|---|---|")
        for name in names:
            cells = [labels.get(name, name)]
            for pistons in (15, 20):
                p = paper.get((name, pistons))
                cells.append("-" if p is None else f"{p:.3f}")
                for study in (first, faithful):
                    row = study.get((name, pistons))
                    cells.append("-" if row is None else ci(row["whole"]["success"]))
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return out


def side(a_or_b):
    if "Row" in a_or_b:
        return a_or_b["Row"]
    before, after = a_or_b["Drop"]
    return f"drop {before} -> {after}"


def strongest(claim):
    """The comparison with the smallest Holm-adjusted p (the first on ties)."""
    return min(claim["comparisons"], key=lambda c: c.get("p_holm", c["p_value"]))


def p_text(p):
    # The exact test's smallest p at 10 against 10 seeds is 2 / 184,756.
    return f"{p:.3f}" if p >= 0.001 else f"{p:.1e}"


def verdict_cell(claim):
    c = strongest(claim)
    spec = c["spec"]
    words = claim["verdict"].replace("_", " ")
    comparisons = claim["comparisons"]
    tally = ", ".join(
        f"{sum(1 for x in comparisons if x['verdict'] == v)} {word}"
        for v, word in (("supported", "support"), ("contradicted", "contradict"))
    )
    return (
        f"**{words}** ({tally}, of {len(comparisons)}); strongest: "
        f"{side(spec['a'])} vs {side(spec['b'])}, "
        f"{spec['n_pistons']} pistons, {METRICS.get(spec['metric'], spec['metric'])}: "
        f"P = {c['poi']['estimate']:.2f}, p = {p_text(c['p_value'])}, "
        f"Holm {p_text(c.get('p_holm', c['p_value']))}"
    )


def claims_table(first_report, faithful_report):
    out = [
        "| the paper's claim | first study (paper-mlp, 5 seeds) | "
        "faithful study (paper-faithful-mlp, 10 seeds) |",
        "|---|---|---|",
    ]
    by_text = {c["text"]: c for c in first_report["claims"]}
    for claim in faithful_report["claims"]:
        before = by_text.get(claim["text"])
        first_cell = "-" if before is None else verdict_cell(before)
        out.append(f"| {claim['text']} | {first_cell} | {verdict_cell(claim)} |")
    out.append("")
    return out


def power_table():
    first, faithful = detectable(FIRST + "/report.md"), detectable(FAITHFUL + "/report.md")
    out = [
        "| pistons | first study: seeds, seed SD, detectable difference | "
        "faithful study: seeds, seed SD, detectable difference |",
        "|---|---|---|",
    ]
    for pistons in (15, 20):
        cells = [str(pistons)]
        for d in (first, faithful):
            seeds, sd, diff = d[pistons]
            cells.append(f"{seeds}, {sd}, {diff}")
        out.append("| " + " | ".join(cells) + " |")
    out.append("")
    return out


E02_ROWS = ["ppo", "rb", "ppos", "mp2all", "alr", "ppo_alr", "rb_alr"]


def split_counts(n, m):
    """{U: number of the C(n+m, n) label splits with that Mann-Whitney U},
    for values without ties."""
    table = {(0, 0): {0: 1}}
    for i in range(n + 1):
        for j in range(m + 1):
            if i == 0 or j == 0:
                table[(i, j)] = {0: 1}
                continue
            out = {}
            # The largest value is an x (it beats all j y's) or a y.
            for u, c in table[(i - 1, j)].items():
                out[u + j] = out.get(u + j, 0) + c
            for u, c in table[(i, j - 1)].items():
                out[u] = out.get(u, 0) + c
            table[(i, j)] = out
    return table[(n, m)]


def chance_rate(n, m):
    """The share of splits on which the two-sided permutation test of
    |PoI - 1/2| gives p < 0.05 when no seed ties another: the rate at which
    it fires between two rows that do not differ (8 of 252 at 5 against 5)."""
    counts = split_counts(n, m)
    total, middle = sum(counts.values()), n * m / 2
    fires = 0
    for u, c in counts.items():
        extreme = sum(cc for uu, cc in counts.items() if abs(uu - middle) >= abs(u - middle))
        fires += c if extreme / total < 0.05 else 0
    return fires / total


def holm_survivors(p_values, alpha=0.05):
    """How many of the p-values Holm's step-down method rejects at alpha."""
    ordered = sorted(p_values)
    for i, p in enumerate(ordered):
        if p > alpha / (len(ordered) - i):
            return i
    return len(ordered)


def e02_pairs(report, labels):
    names = {labels[n] for n in E02_ROWS}
    return [
        pair
        for p in report["pistons"]
        for t in p["pair_tables"]
        for pair in t["pairs"]
        if pair["a"] in names and pair["b"] in names
    ]


def chance_table(first_report, faithful_report, labels):
    out = [
        "| study | seeds a row | pair tests | p < 0.05 (and the interval off 1/2) | "
        "expected by chance | left after Holm over all of them |",
        "|---|---|---|---|---|---|",
    ]
    for name, report in (("first", first_report), ("faithful", faithful_report)):
        pairs = e02_pairs(report, labels)
        seeds = len(report["pistons"][0]["rows"][0]["seeds"])
        rate = chance_rate(seeds, seeds)
        passed = sum(1 for x in pairs if x["distinguishable"])
        out.append(
            f"| {name} | {seeds} | {len(pairs)} | {passed} | "
            f"{rate * len(pairs):.1f} ({rate * 100:.2f}% of splits) | "
            f"{holm_survivors([x['p_value'] for x in pairs])} |"
        )
    out.append("")
    return out


def pair_counts(report):
    """(distinguishable, total) pair tests per pistons over all pair tables."""
    out = {}
    for p in report["pistons"]:
        pairs = [pair for t in p["pair_tables"] for pair in t["pairs"]]
        out[p["n_pistons"]] = (sum(1 for x in pairs if x["distinguishable"]), len(pairs))
    return out


def ablation_table(faithful, entropy_report, labels):
    entropy = rows_by_name(entropy_report)
    out = [
        "| row | pistons | c2 = 0.1: whole-run success | last-100 success | late entropy | "
        "c2 = 0.01: whole-run success | last-100 success | late entropy |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for pistons in (15, 20):
        for name in ("ppo", "rb", "ppos", "alr"):
            cells = [labels.get(name, name), str(pistons)]
            for study in (faithful, entropy):
                row = study[(name, pistons)]
                h = late_entropy(row)
                cells += [
                    ci(row["whole"]["success"]),
                    ci(row["last"]["success"]),
                    "-" if h is None else f"{h:.3f}",
                ]
            out.append("| " + " | ".join(cells) + " |")
    out.append("")
    counts = pair_counts(entropy_report)
    out.append(
        "Pair tests between the four c2 = 0.01 rows (6 pairs x 3 statistics: last-100 "
        "success, success AUC, whole-run return) distinguishable from seed noise: "
        + "; ".join(f"{d} of {t} at {p} pistons" for p, (d, t) in sorted(counts.items()))
        + "."
    )
    out.append("")
    return out


def block():
    first_report, faithful_report = load(FIRST + "/report.json"), load(FAITHFUL + "/report.json")
    first, faithful = rows_by_name(first_report), rows_by_name(faithful_report)
    labels = {name: row["label"] for (name, _), row in faithful.items()}
    out = [BEGIN, "", "### Whole-run success, the paper's run beside both studies", ""]
    out.append(
        "Mean [95% bootstrap CI] over seeds; the paper's numbers are single runs on its CNN. "
        "Generated by `python3 scripts/study_side_by_side.py` from the committed reports."
    )
    out.append("")
    out += success_tables(first, faithful, paper_success(), labels)
    out += ["### The paper's claims in both studies", ""]
    out.append(
        "Each verdict with its strongest comparison (the smallest Holm-adjusted p over the "
        "claim's comparisons): P(A > B) over seeds, the permutation p and Holm's p."
    )
    out.append("")
    out += claims_table(first_report, faithful_report)
    out += ["### What each design detects", ""]
    out.append(
        "The smallest whole-run success difference between two rows that the permutation "
        "test at p < 0.05 finds with 80% power, at the seed SD each study measured "
        "(`compare::power`, before Holm's adjustment)."
    )
    out.append("")
    out += power_table()
    out += ["### Pair tests between the seven e = 0.2 rows, against chance", ""]
    out.append(
        "The report's pair tables compare every two rows on three statistics (last-100 "
        "success, success AUC, whole-run return) at both piston counts: 21 pairs x 3 x 2 = "
        "126 tests among the e = 0.2 rows, uncorrected. Chance is the share of label splits "
        "on which the test fires between rows that do not differ (exact, no ties); the "
        "tests share rows, so the count scatters more than a binomial one would."
    )
    out.append("")
    out += chance_table(first_report, faithful_report, labels)
    if os.path.exists(os.path.join(ROOT, ENTROPY, "report.json")):
        out += ["### The entropy ablation: c2 = 0.01 beside c2 = 0.1", ""]
        out.append(
            "Both on paper-faithful-mlp, ten seeds; late entropy is the mean over each "
            "seed's updates of its last 100 episodes, then over seeds (uniform: ln 3 = 1.099 nats)."
        )
        out.append("")
        out += ablation_table(faithful, load(ENTROPY + "/report.json"), labels)
    out.append(END)
    return "\n".join(out) + "\n"


def splice(text, new_block):
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < start:
        raise SystemExit(f"no {BEGIN} ... {END} block in the file: add the two markers")
    return text[:start] + new_block + text[end + len(END) + 1:]


def main(argv):
    fresh = block()
    if len(argv) == 1:
        sys.stdout.write(fresh)
        return 0
    if len(argv) != 3 or argv[1] not in ("--check", "--write"):
        raise SystemExit(__doc__)
    path = argv[2]
    with open(path, encoding="utf-8") as f:
        text = f.read()
    updated = splice(text, fresh)
    if argv[1] == "--write":
        with open(path, "w", encoding="utf-8") as f:
            f.write(updated)
        return 0
    if updated != text:
        sys.stderr.write(
            f"{path}: the side-by-side block differs from what the committed reports give; "
            f"rewrite it with `python3 scripts/study_side_by_side.py --write {path}`\n"
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
