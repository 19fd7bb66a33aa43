#!/usr/bin/python3
"""Two or more scorecards side by side: each claim's verdicts and measured numbers per scorecard,
and which claims change between them (e.g. the reduced and the full-size Table 1 campaigns).

usage: /usr/bin/python3 tools/scorecard_compare.py A.md B.md [C.md ...] --labels "scale 0.4" "scale 1" [...]
           [--out FILE.md] [--title TEXT]

Each input is a scorecard written by tools/scorecard.py; its '## Summary' table is read (claim, the
paper's statement, one verdict column per sigma3, the measured numbers at the first sigma3). A
claim "changes" when any of its verdicts differs between the scorecards (the verdict's word: the counts
after "not resolved" do not count).
"""
import argparse
import os
import sys
from demtools.report import emit


def read_summary(path):
    """{claim: {"paper": text, "verdicts": {header: verdict}, "measured": text}}, column headers, in order."""
    rows, order, head = {}, [], None
    in_summary = False
    for line in open(path):
        line = line.rstrip("\n")
        if line.startswith("## "):
            in_summary = line.strip() == "## Summary"
            continue
        if not in_summary or not line.startswith("|"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if head is None:
            head = cells
            continue
        if set(line.replace("|", "").strip()) <= set("-: "):
            continue
        if len(cells) != len(head):
            raise ValueError(f"{path}: a summary row has {len(cells)} cells, the header {len(head)}: {line}")
        claim = cells[0]
        rows[claim] = {"paper": cells[1], "verdicts": dict(zip(head[2:-1], cells[2:-1])), "measured": cells[-1]}
        order.append(claim)
    if head is None:
        raise ValueError(f"{path}: no '## Summary' table")
    return rows, order, head[2:-1]


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scorecards", nargs="+")
    ap.add_argument("--labels", nargs="+", required=True)
    ap.add_argument("--out")
    ap.add_argument("--title", default="Scorecards side by side")
    a = ap.parse_args(argv)
    if len(a.labels) != len(a.scorecards) or len(a.scorecards) < 2:
        sys.exit("scorecard_compare: give two or more scorecards and one --labels entry each")
    cards = [read_summary(p) for p in a.scorecards]
    order = list(cards[0][1]) + [c for card in cards[1:] for c in card[1] if c not in cards[0][1]]
    sig = cards[0][2]
    out = [f"# {a.title}\n", "Made by `tools/scorecard_compare.py " + " ".join(os.path.relpath(p) for p in a.scorecards)
           + " --labels " + " ".join(f'"{x}"' for x in a.labels) + "` from the summary tables of the scorecards.\n",
           "| claim | the paper | " + " | ".join(f"{lab}: {s}" for lab in a.labels for s in sig) + " | changes | "
           + " | ".join(f"measured, {lab}" for lab in a.labels) + " |",
           "|---|---|" + "---|" * (len(a.labels) * len(sig)) + "---|" + "---|" * len(a.labels)]
    changed = []
    for claim in order:
        got = [card[0].get(claim) for card in cards]
        paper = next(g["paper"] for g in got if g)
        verdicts = [[(g["verdicts"].get(s, "n/a") if g else "n/a") for s in sig] for g in got]
        word = [[x.split(" (")[0] for x in v] for v in verdicts]  # "not resolved (1 yes, ...)": the word decides
        differs = any(v != word[0] for v in word[1:])
        if differs:
            changed.append(claim)
        out.append(f"| {claim} | {paper} | " + " | ".join(x for v in verdicts for x in v) + f" | {'**yes**' if differs else 'no'} | "
                   + " | ".join(g["measured"] if g else "" for g in got) + " |")
    out.append(f"\n{len(changed)} of {len(order)} claims change: {', '.join(changed) if changed else 'none'}.\n")
    return emit(out, a.out)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
