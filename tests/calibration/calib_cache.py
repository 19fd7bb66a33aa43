"""Reading dem_calibrate's simulation cache in the calibration tests (src/calib/sim_runner.cpp
write_result_file: '# key = value' header lines, then x,y1,y2 rows, then '# end = <rows>')."""
import glob
import os


def cached_results(cache):
    """[(path, header dict, rows of floats)] of every result in <cache>/runs, sorted by path."""
    out = []
    for f in sorted(glob.glob(os.path.join(cache, "runs", "*.csv"))):
        h, rows = {}, []
        with open(f) as fh:
            for line in fh:
                if line.startswith("#"):
                    k, _, v = line[1:].partition("=")
                    h[k.strip()] = v.strip()
                elif line.strip():
                    try:
                        rows.append([float(c) for c in line.split(",")])
                    except ValueError:
                        pass  # the column-name line
        out.append((f, h, rows))
    return out


def whole(h, rows):
    """Whether a cached entry is whole: its end line counts its rows (format 2; format 1 has none)."""
    if h.get("format", "1") == "1":
        return "ok" in h and "kind" in h
    return "end" in h and h["end"].isdigit() and int(h["end"]) == len(rows)
