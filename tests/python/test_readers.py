"""tools/demtools/readers.py on small files written here: the results.h5 status (every status value,
no attribute, a missing and a truncated file), the config and the time series of a results.h5,
timeseries.csv, runs.csv, summary.csv, a sweep file and an expanded sweep's lists."""
import os
import shutil
import sys
import tempfile
import tomllib
import unittest

import h5py
import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "tools"))
from demtools import readers  # noqa: E402

STATUSES = ["complete", "running", "halted at step 120 (--halt-after-steps)",
            "stopped after isotropic (shear.enabled = false)", "failed: numerical fault at step 7"]

CONFIG = """[sample]
rubber_content_pct = 10.0
seed = 3

[isotropic]
sigma0_kPa = 100.0

[shear]
b = 0.4
"""


def write_results(d, status=None, config=CONFIG, stage=None, extra=None, as_bytes=False):
    """d/results.h5 with the given status attribute (None: none), config and /timeseries columns."""
    os.makedirs(d, exist_ok=True)
    p = os.path.join(d, "results.h5")
    with h5py.File(p, "w") as f:
        if status is not None:
            f.attrs["status"] = np.bytes_(status.encode()) if as_bytes else status
        if config is not None:
            f.attrs["config"] = config
        if stage is not None:
            g = f.create_group("timeseries")
            g["stage"] = np.asarray(stage, dtype=np.int32)
            for k, v in (extra or {}).items():
                g[k] = v
    return p


class Tmp(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="demtools_")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def path(self, *parts):
        return os.path.join(self.tmp, *parts)


class Status(Tmp):
    def test_every_status_value(self):
        for i, s in enumerate(STATUSES):
            for as_bytes in (False, True):
                d = self.path(f"t{i}{as_bytes}")
                p = write_results(d, status=s, as_bytes=as_bytes)
                self.assertEqual(readers.folder_status(d), s)
                self.assertEqual(readers.read_status(p), s)
                self.assertEqual(readers.read_status(d), s)

    def test_no_attribute(self):
        d = self.path("noattr")
        write_results(d)
        self.assertEqual(readers.folder_status(d), "unknown")
        self.assertEqual(readers.read_status(d, default=""), "")

    def test_missing_file(self):
        self.assertEqual(readers.folder_status(self.path("absent")), "none")
        with self.assertRaises(OSError):
            readers.read_status(self.path("absent"))

    def test_truncated_file(self):
        d = self.path("trunc")
        p = write_results(d, status="complete", stage=[2, 3, 4], extra={"eps1": np.zeros(3)})
        with open(p, "r+b") as fh:
            fh.truncate(100)
        s = readers.folder_status(d)
        self.assertTrue(s.startswith("unreadable: "), s)
        self.assertEqual(readers.folder_status(d, unreadable="unreadable (being written)"),
                         "unreadable (being written)")
        with self.assertRaises(OSError):
            readers.read_status(d)

    def test_text_attr(self):
        d = self.path("attr")
        p = write_results(d, status="complete")
        with h5py.File(p, "a") as f:
            f.attrs["code_version"] = np.bytes_(b"0.9.0 (abc123)")
        self.assertEqual(readers.text_attr(d, "code_version"), "0.9.0 (abc123)")
        self.assertEqual(readers.text_attr(p, "prepared_sample"), "")

    def test_as_str(self):
        self.assertEqual(readers.as_str(b"x"), "x")
        self.assertEqual(readers.as_str(np.array(b"y")), "y")
        self.assertEqual(readers.as_str(3), "3")


class Results(Tmp):
    def test_config(self):
        p = write_results(self.path("c"), status="complete")
        with h5py.File(p, "r") as f:
            cfg = readers.config(f.attrs)
        self.assertEqual(cfg["shear"]["b"], 0.4)
        self.assertEqual(readers.flatten(cfg)["sample.rubber_content_pct"], 10.0)
        self.assertEqual(readers.config({}), {})
        with self.assertRaises(tomllib.TOMLDecodeError):
            readers.config({"config": "[sample\nx = 1"})

    def test_timeseries(self):
        stage = [2, 3, 3, 4, 4, 4]
        eps1 = np.array([0, 0, 0, 0.001, 0.002, 0.003])
        pdf = np.arange(12.0).reshape(6, 2)
        d = self.path("ts")
        write_results(d, status="complete", stage=stage,
                      extra={"eps1": eps1, "pdf_fn": pdf, "short": np.arange(2.0)})
        ts = readers.timeseries(d)
        self.assertEqual(sorted(ts), ["eps1", "pdf_fn", "short", "stage"])
        np.testing.assert_array_equal(ts["eps1"], eps1)
        self.assertEqual(ts["stage"].dtype, np.int32)
        self.assertEqual(sorted(readers.timeseries(d, ndim=1)), ["eps1", "short", "stage"])
        sh = readers.timeseries(os.path.join(d, "results.h5"), stage=4)
        self.assertEqual(sorted(sh), ["eps1", "pdf_fn", "stage"])  # 'short' has not one row per step
        np.testing.assert_array_equal(sh["eps1"], eps1[3:])
        np.testing.assert_array_equal(sh["pdf_fn"], pdf[3:])
        self.assertEqual(len(readers.timeseries(d, stage=9)["eps1"]), 0)

    def test_timeseries_missing(self):
        d = self.path("nots")
        write_results(d, status="running")
        self.assertEqual(readers.timeseries(d), {})
        with h5py.File(os.path.join(d, "results.h5"), "a") as f:
            f.create_group("timeseries")["eps1"] = np.zeros(3)
        self.assertEqual(readers.timeseries(d, stage=4), {})  # no stage column
        with self.assertRaises(OSError):
            readers.timeseries(self.path("absent"))

    def test_differing(self):
        a = {"x": np.array([1.0, 2.0]), "y": np.array([1, 2], dtype=np.int32)}
        self.assertEqual(readers.differing(a, dict(a)), [])
        self.assertEqual(readers.differing(a, {"x": np.array([1.0, 2.0 + 1e-15]), "y": a["y"]}), ["x"])
        self.assertEqual(readers.differing(a, {"x": a["x"], "y": a["y"].astype(np.int64)}), ["y"])
        self.assertEqual(readers.differing({"z": np.zeros(2)}, {"z": np.zeros(2, dtype=np.int64)}), ["z"])  # same bytes
        self.assertEqual(readers.differing(a, {"x": a["x"]}), ["y"])
        self.assertEqual(readers.differing({"x": np.zeros(2)}, {"x": np.zeros(3)}), ["x"])

    def test_checkpoints_and_snapshots(self):
        d = self.path("out")
        self.assertEqual((readers.checkpoints(d), readers.snapshot_names(d)), ([], []))
        for sub, names in (("checkpoints", ["ckpt_00002000.h5", "ckpt_00001000.h5", "ckpt_00003000.h5.tmp",
                                            "other.h5"]),
                           ("snapshots", ["eps1_5.h5", "eps1_0.h5", "snapshots.xdmf"])):
            os.makedirs(os.path.join(d, sub))
            for n in names:
                open(os.path.join(d, sub, n), "w").close()
        self.assertEqual(readers.checkpoints(d), [os.path.join(d, "checkpoints", n)
                                                  for n in ("ckpt_00001000.h5", "ckpt_00002000.h5")])
        self.assertEqual(readers.snapshot_names(d), ["eps1_0.h5", "eps1_5.h5"])

    def test_find_results(self):
        for n in ("b/t2", "a/t1", "t0"):
            write_results(self.path("sw", n), status="complete")
        paths, root = readers.find_results(self.path("sw"))
        self.assertEqual([os.path.relpath(p, root) for p in paths],
                         ["a/t1/results.h5", "b/t2/results.h5", "t0/results.h5"])
        paths, root = readers.find_results(self.path("sw", "t0"))
        self.assertEqual((paths, root), ([self.path("sw", "t0", "results.h5")], self.path("sw")))
        self.assertEqual(readers.find_results(self.path("sw", "none"))[0], [])


class Csv(Tmp):
    def test_timeseries_csv(self):
        p = self.path("timeseries.csv")
        with open(p, "w") as fh:
            fh.write("step,stage,eps1_frac,Zm\n0,2,0,4.1\n10,4,0.001,4.2\n")
        c = readers.timeseries_csv(p)
        np.testing.assert_array_equal(c["stage"], [2, 4])
        np.testing.assert_array_equal(c["eps1_frac"], [0, 0.001])
        with open(p, "w") as fh:  # written before the unit suffixes
            fh.write("step,eps1,sigma3\n0,0.5,1e5\n")
        c = readers.timeseries_csv(p)
        self.assertEqual((c["eps1_frac"][0], c["sigma3_Pa"][0]), (0.5, 1e5))
        with open(p, "w") as fh:  # the header only: a run that has written no row yet
            fh.write("step,stage\n")
        self.assertEqual(len(readers.timeseries_csv(p)["stage"]), 0)

    def test_runs(self):
        d = self.path("t")
        os.makedirs(d)
        self.assertEqual(readers.read_runs(d), [])
        with open(os.path.join(d, "runs.csv"), "w") as fh:
            fh.write("attempt,action,exit_code,wall_seconds\n1,start,3,1.5\n2,resume ckpt_10.h5,0,2\n")
        rows = readers.read_runs(d)
        self.assertEqual([r["action"] for r in rows], ["start", "resume ckpt_10.h5"])
        self.assertEqual(rows[0]["exit_code"], "3")

    def test_summary_rows(self):
        os.makedirs(self.path("sw", "summary"))
        with open(self.path("sw", "summary", "summary.csv"), "w") as fh:
            fh.write("test,status,phi_p_deg\nCS-100-b0.0,complete,\nCS-100-b0.2,running,31.5\n")
        rows = readers.summary_rows(self.path("sw"))
        self.assertEqual([r["_dir"] for r in rows], [self.path("sw", "CS-100-b0.0"), self.path("sw", "CS-100-b0.2")])
        self.assertTrue(np.isnan(readers.number(rows[0]["phi_p_deg"])))
        self.assertEqual(readers.number(rows[1]["phi_p_deg"]), 31.5)
        self.assertTrue(np.isnan(readers.number(None)))


class Sweep(Tmp):
    def test_sweep_file(self):
        spec = readers.read_toml(os.path.join(REPO, "job_scripts", "table1.toml"))
        axes = readers.flatten(spec["axes"])
        self.assertEqual(axes["shear.b"], [0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
        self.assertEqual(axes["isotropic.sigma0_kPa"], [100.0, 200.0])
        self.assertEqual(readers.flatten({"a": {"b": {"c": 1}}, "d": 2}), {"a.b.c": 1, "d": 2})
        bad = self.path("bad.toml")
        with open(bad, "w") as fh:
            fh.write("[axes\n")
        with self.assertRaises(tomllib.TOMLDecodeError):
            readers.read_toml(bad)

    def test_expanded_sweep(self):
        out = self.path("sw")
        os.makedirs(out)
        with self.assertRaises(SystemExit) as e:
            readers.sweep_tests(out)
        self.assertIn("no tests.txt", str(e.exception.code))
        self.assertEqual(readers.read_preparations(out), {})
        with open(os.path.join(out, "tests.txt"), "w") as fh:
            fh.write("t0\n\nt1\n")
        with open(os.path.join(out, "preparations.txt"), "w") as fh:
            fh.write("t0 k1\nt1 k1\n")
        self.assertEqual(readers.sweep_tests(out), ["t0", "t1"])
        self.assertEqual(readers.read_preparations(out), {"t0": "k1", "t1": "k1"})


if __name__ == "__main__":
    unittest.main()
