#!/usr/bin/python3
"""The diagnosis' two gates on the same synthetic data: a dataset made with one effect on (the loop
not told) and a control made without it, each calibrated with diagnosis.gate = noise and = paired.

  gate_study.py --exe build/bin/dem_calibrate --config tests/calibration/undeclared_tiny.toml \
      --effect cohesion --param cohesion.f --value 0.3 --noise-seeds 2 3 4 --work DIR [--np 1] [--out FILE.md] [--check]

Both loops of a dataset share one cache: they run the same simulations up to the gate, and the
paired gate adds the refitted points at the fresh seeds. --check exits 1 unless the paired gate
names the effect on its dataset and nothing on the control.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from undeclared_effect import mpi_env, mpi_prefix, run, set_keys  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--exe", required=True)
    ap.add_argument("--mpiexec", default="mpiexec")
    ap.add_argument("--np", type=int, default=1)
    ap.add_argument("--config", required=True)
    ap.add_argument("--effect", required=True)
    ap.add_argument("--param", required=True)
    ap.add_argument("--value", type=float, required=True)
    ap.add_argument("--noise-seeds", type=int, nargs="+", default=[2, 3, 4])
    ap.add_argument("--work", required=True)
    ap.add_argument("--out")
    ap.add_argument("--check", action="store_true")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    env = mpi_env(os.path.join(a.work, "cache"))
    mpi = mpi_prefix(a.mpiexec, a.np)
    base = set_keys(open(a.config).read(), [f"diagnosis.noise_seeds=[{', '.join(map(str, a.noise_seeds))}]"])
    rows = []
    for label, effect in ((f"{a.effect} {a.param} = {a.value:g}", a.effect), ("control (no effect)", "")):
        d = os.path.join(a.work, effect or "control")
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        syn = os.path.join(d, "synthesize.toml")
        extra = f'\neffect = "{effect}"\nvalues = {{ "{a.param}" = {a.value} }}\n' if effect else "\n"
        open(syn, "w").write(base.rstrip() + "\n" + extra)
        data, truth = os.path.join(d, "data"), os.path.join(d, "truth.json")
        run(mpi + [a.exe, "--synthesize", "--config", syn, "--out", data, "--truth", truth, "--quiet"], env)
        for gate in ("noise", "paired"):
            cfg = os.path.join(d, f"loop_{gate}.toml")
            open(cfg, "w").write(set_keys(base, [f'diagnosis.gate="{gate}"']))
            out = os.path.join(d, f"report_{gate}")
            run(mpi + [a.exe, "--data", data, "--config", cfg, "--out", out, "--no-plot", "--quiet"], env)
            rep = json.load(open(os.path.join(out, "report.json")))
            e, dg = rep["errors"], rep["diagnosis"]
            fin = e.get("final", e["base"])
            rows.append(dict(data=label, effect=effect, gate=gate, winner=dg["winner"], verdict=dg["verdict"],
                             J_base=e["base"]["calibration_J"], J_final=fin["calibration_J"],
                             V_base=e["base"].get("validation_J"), V_final=fin.get("validation_J"),
                             J_noise=dg["noise"]["noise_J"], sims=rep["runtime"]["simulations_run"]))
    out = ["| data | gate | winner | calibration J base -> final | held-out J base -> final | noise-only J | verdict |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['data']} | {r['gate']} | {r['winner'] or 'none'} | {r['J_base']:.4f} -> {r['J_final']:.4f} | "
                   f"{r['V_base']:.4f} -> {r['V_final']:.4f} | {r['J_noise']:.4f} | {r['verdict']} |")
    text = "\n".join(out) + "\n"
    print(text)
    if a.out:
        open(a.out, "w").write(text)
    if a.check:
        ok = all((r["winner"] == r["effect"]) if r["effect"] else r["winner"] is None for r in rows if r["gate"] == "paired")
        print("check:", "ok" if ok else "FAIL")
        return 0 if ok else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
