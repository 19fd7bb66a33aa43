#!/usr/bin/python3
"""The study options of undeclared_effect.py (--set for the loop's config, --protocol for both):
set_keys replaces a key in its own section only, adds a key the file leaves at its default, keeps
the text TOML, and refuses a section that is not there. ctest label "unit"."""
import importlib.util
import os
import sys
import tomllib

here = os.path.dirname(os.path.abspath(__file__))
spec = importlib.util.spec_from_file_location("undeclared_effect", os.path.join(here, "undeclared_effect.py"))
u = importlib.util.module_from_spec(spec)
spec.loader.exec_module(u)

text = open(os.path.join(here, "undeclared_larger.toml")).read()
base = tomllib.loads(text)
out = tomllib.loads(u.set_keys(text, ["calibration.maxeval=24", "calibration.restart=false",
                                      "solver.sample.scale=0.25", "calibration.seeds=[1, 2]"]))
fails = []
def check(cond, what):
    if not cond:
        fails.append(what)
check(out["calibration"]["maxeval"] == 24, "maxeval replaced")
check(out["calibration"]["restart"] is False, "restart added to [calibration]")
check(out["calibration"]["seeds"] == [1, 2], "a list value")
check(out["solver"]["sample"]["scale"] == 0.25, "a dotted section")
# nothing else moved: the same key name in another section ([diagnosis] confirm_maxeval, the
# [[calibration.param]] tables) is untouched
check(out["diagnosis"] == base["diagnosis"], "[diagnosis] untouched")
check(out["calibration"]["param"] == base["calibration"]["param"], "[[calibration.param]] untouched")
check(out["synthesize"] == base["synthesize"], "[synthesize] untouched")
check(u.set_keys(text, []) == text, "no option, same text")
# "lo" is a key of the [[calibration.param]] tables only: set in [calibration] it is added there
scoped = tomllib.loads(u.set_keys(text, ["calibration.lo=5.0"]))
check(scoped["calibration"].get("lo") == 5.0 and scoped["calibration"]["param"] == base["calibration"]["param"],
      "a key is set in its own section only")
try:
    u.set_keys(text, ["nosuchsection.key=1"])
    fails.append("a missing section was accepted")
except SystemExit:
    pass
try:
    u.set_keys(text, ["calibration.maxeval"])
    fails.append("a key without a value was accepted")
except SystemExit:
    pass
if fails:
    sys.exit("FAIL: " + "; ".join(fails))
print("PASS")
