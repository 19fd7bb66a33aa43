"""Writing a tool's Markdown report (tools/scorecard.py, scorecard_compare.py, coordination.py,
seed_scatter.py)."""


def emit(lines, out=None):
    """The lines joined into one text, written to `out` when given and printed; returns 0, the
    tool's exit code."""
    text = "\n".join(lines) + "\n"
    if out:
        with open(out, "w") as f:
            f.write(text)
    print(text)
    return 0
