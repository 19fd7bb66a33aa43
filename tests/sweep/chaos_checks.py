"""What the chaos test (tests/sweep/test_chaos.py) checks on the sweep it attacks: that a complete
result, once seen, is never written again (Watch: inode and sha256 of its files, its runs.csv rows),
that no fault turns into a 'failed' status, and that every result equals the uninterrupted
reference bit for bit (same_bits)."""
import hashlib
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools"))
from demtools import readers  # noqa: E402


def sha256(p):
    h = hashlib.sha256()
    with open(p, "rb") as fh:
        for b in iter(lambda: fh.read(1 << 20), b""):
            h.update(b)
    return h.hexdigest()


def read_status(d):
    """The status of d/results.h5 ('' without the attribute), None while it cannot be read."""
    try:
        return readers.read_status(os.path.join(d, "results.h5"), default="")
    except (OSError, KeyError):
        return None  # (renamed over while opening: read again at the next poll)


class Watch:
    """Every test folder and shared preparation of a sweep, polled: the first time a folder holds a
    finished result (a test: status 'complete'; a preparation: 'stopped after isotropic' with its
    sample.h5) its files' inodes and sha256 and its runs.csv row count are recorded; any later
    change of them (or of results.h5's inode, mtime or size) is a violation. A 'failed' status seen at any poll is recorded too."""

    def __init__(self, sweep, names, preps):
        self.dirs = {n: ("test", os.path.join(sweep, n)) for n in names}
        self.dirs.update({f"_prep/{k}": ("prep", os.path.join(sweep, "_prep", k)) for k in sorted(set(preps.values()))})
        self.seen = {}
        self.done = {}  # label -> {"files": {name: (ino, sha)}, "rows": n}
        self.violations = []
        self.failed = {}

    def files_of(self, kind):
        return ("results.h5", "timeseries.csv") + (("sample.h5",) if kind == "prep" else ())

    def poll(self):
        # a file is identified by (inode, mtime, size), not by its inode alone: a results.h5 written
        # by rename can land on the inode number its predecessor freed
        def ident(path):
            st = os.stat(path)
            return (st.st_ino, st.st_mtime_ns, st.st_size)

        for label, (kind, d) in self.dirs.items():
            res = os.path.join(d, "results.h5")
            try:
                seen = ident(res)
            except OSError:
                continue
            if self.seen.get(label) == seen:
                continue
            if label in self.done:
                self.violations.append(f"{label}: results.h5 replaced after it was finished (inode, mtime, size "
                                       f"{self.done[label]['ident']} -> {seen})")
                self.seen[label] = seen
                continue
            st = read_status(d)
            if st is None:
                continue
            try:
                if ident(res) != seen:
                    continue  # replaced while its status was read: read again at the next poll
            except OSError:
                continue
            self.seen[label] = seen
            if st.startswith("failed"):
                self.failed[label] = st
            finished = st == "complete" if kind == "test" else (
                st.startswith("stopped after isotropic") and os.path.exists(os.path.join(d, "sample.h5")))
            if finished:
                self.done[label] = {"ident": seen,
                                    "files": {f: (os.stat(os.path.join(d, f)).st_ino, sha256(os.path.join(d, f)))
                                              for f in self.files_of(kind)},
                                    "rows": len(readers.read_runs(d))}

    def final(self):
        """Violations after a last poll: a finished folder's files changed or a run added to it."""
        self.poll()
        out = list(self.violations)
        for label, rec in self.done.items():
            kind, d = self.dirs[label]
            for f, (ino, sha) in rec["files"].items():
                p = os.path.join(d, f)
                now = (os.stat(p).st_ino, sha256(p)) if os.path.exists(p) else None
                if now != (ino, sha):
                    out.append(f"{label}/{f} changed after the folder was finished")
            rows = readers.read_runs(d)
            if len(rows) != rec["rows"]:
                out.append(f"{label}: {len(rows) - rec['rows']} run(s) started after it was finished "
                           f"({[r['action'] for r in rows[rec['rows']:]]})")
        return out


def same_bits(d_ref, d):
    """'' when every /timeseries dataset of d/results.h5 and d/timeseries.csv equal d_ref's bit for
    bit, else what differs."""
    diff = readers.differing(readers.timeseries(d_ref), readers.timeseries(d))
    if diff:
        return f"/timeseries differs: {diff[:6]}"
    with open(os.path.join(d_ref, "timeseries.csv"), "rb") as a, open(os.path.join(d, "timeseries.csv"), "rb") as b:
        if a.read() != b.read():
            return "timeseries.csv differs"
    return ""
