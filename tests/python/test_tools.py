"""The rest of tools/demtools on small files written here (figures_data.Test: the shearing rows and
notes of a results.h5; report.emit), and the command-line scripts in tools/ that import the
package, run by path as the job scripts run them (sweep.py test-status, plot_triaxial.py)."""
import contextlib
import io
import os
import subprocess
import sys
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_readers import REPO, STATUSES, Tmp, write_results  # noqa: E402
from demtools import figures_data, report  # noqa: E402

TOOLS = os.path.join(REPO, "tools")


def shear_run(d, status="complete", rc=10.0):
    """A results.h5 with 2 rows before shearing and 3 shearing rows."""
    cfg = f"[sample]\nrubber_content_pct = {rc}\n[shear]\nb = 0.4\n[isotropic]\nsigma0_kPa = 100.0\n[stats]\npdf_max = 4.0\n"
    return write_results(d, status=status, config=cfg, stage=[2, 3, 4, 4, 4], extra={
        "eps1": np.array([0, 0, 0.001, 0.002, 0.003]), "epsv": np.zeros(5),
        "eta": np.array([0, 0, 0.1, 0.3, 0.2]), "b_measured": np.full(5, 0.4),
        "Zrr": np.ones(5), "Nc_rr": np.array([0, 0, 0, 2, 2]), "strong_ratio_rr": np.full(5, 0.5),
        "pdf_fn": np.ones((5, 8))})


class FiguresData(Tmp):
    def test_shearing_rows(self):
        p = shear_run(self.path("sw", "t1"))
        t = figures_data.Test(p, self.path("sw"))
        self.assertEqual((t.name, t.status, t.RC, t.b, t.sigma3, t.n_rows), ("t1", "complete", 10.0, 0.4, 100.0, 3))
        np.testing.assert_array_equal(t.eps1_pct(), [0.1, 0.2, 0.3])
        np.testing.assert_array_equal(t.cols["strong_ratio_rr"], [np.nan, 0.5, 0.5])  # undefined where Nc_rr = 0
        self.assertEqual((t.pdf_fn.shape, t.bins, t.dx), ((3, 8), 8, 0.5))
        self.assertEqual(t.notes, [])
        self.assertEqual(figures_data.peak(t, "eta"), (0.3, 0.2, False))

    def test_notes(self):
        t = figures_data.Test(shear_run(self.path("r"), status="running", rc=0.0), None)
        self.assertEqual(t.notes, ["status 'running': shearing incomplete"])
        self.assertTrue(np.isnan(t.cols["Zrr"]).all())  # no rubber particles
        t = figures_data.Test(write_results(self.path("n"), status="failed: x"), None)
        self.assertEqual((t.notes, t.usable), (["no time series"], False))
        t = figures_data.Test(write_results(self.path("i"), status="halted", stage=[2, 3]), None)
        self.assertEqual(t.notes, ["no shearing rows (stage 4); status 'halted'"])


class Report(Tmp):
    def test_emit(self):
        out = self.path("r.md")
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            rc = report.emit(["# T", "a"], out)
        with open(out) as fh:
            self.assertEqual((rc, fh.read(), buf.getvalue()), (0, "# T\na\n", "# T\na\n\n"))


class Scripts(Tmp):
    def run_tool(self, *args):
        return subprocess.run([sys.executable, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def test_sweep_test_status(self):
        for i, s in enumerate(STATUSES):
            write_results(self.path(f"t{i}"), status=s)
            r = self.run_tool(os.path.join(TOOLS, "sweep.py"), "test-status", self.path(f"t{i}"))
            self.assertEqual((r.returncode, r.stdout), (0, s + "\n"), r.stderr)
        r = self.run_tool(os.path.join(TOOLS, "sweep.py"), "test-status", self.path("absent"))
        self.assertEqual(r.stdout, "none\n")

    def test_plot_triaxial(self):
        p = shear_run(self.path("t"))
        import h5py
        with h5py.File(p, "a") as f:
            f.attrs["config_non_defaults"] = "[shear]\nb = 0.4"
        png = self.path("t.png")
        r = self.run_tool(os.path.join(TOOLS, "plot_triaxial.py"), p, png)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("3 rows, peak eta 0.300 at eps1 0.20 %", r.stdout)
        self.assertTrue(os.path.getsize(png) > 0)
        p = write_results(self.path("i"), status="halted", stage=[2, 3], extra={"eps1": np.zeros(2)})
        r = self.run_tool(os.path.join(TOOLS, "plot_triaxial.py"), p, png)
        self.assertEqual(r.returncode, 1)
        self.assertIn("no shearing rows (status: halted)", r.stderr)


if __name__ == "__main__":
    unittest.main()
