"""Run under ParaView's own Python (``xvfb-run -a pvpython paraview_check.py FOLDER PICTURE REPORT [--loaded]``):
load the state script of FOLDER as `pvpython open_in_paraview.py PICTURE` does (with ``--loaded``: as File >
Load State may, without ``__file__``, from FOLDER as the current directory), then write what ParaView built
(its sources and the files its readers open, the colour maps' ranges, the scalar bars) into the JSON file
REPORT for the test to read."""

import json
import os
import runpy
import sys

folder, picture, report = sys.argv[1:4]
loaded = "--loaded" in sys.argv[4:]
script = os.path.join(folder, "open_in_paraview.py")
sys.argv = [script, picture]
if loaded:
    os.chdir(folder)
    with open(script) as fh:
        code = compile(fh.read(), "open_in_paraview.py", "exec")
    exec(code, {"__name__": "__main__"})
else:
    runpy.run_path(script, run_name="__main__")

from paraview.simple import GetActiveView, GetScalarBar, GetSources  # noqa: E402

view = GetActiveView()
found = {"sources": sorted(name for name, _ in GetSources()), "files": []}
for proxy in GetSources().values():
    if hasattr(proxy, "FileName"):
        name = proxy.FileName
        name = name.GetData() if hasattr(name, "GetData") else name  # a property object, or its value
        found["files"] += [str(n) for n in name] if isinstance(name, (list, tuple)) else [str(name)]
bars = []
for rep in view.Representations:  # the colour maps of what is shown, and their bars where visible
    if "ColorArrayName" not in rep.ListProperties() or not rep.Visibility:  # the bars are representations too
        continue
    lut = rep.LookupTable
    if lut is None:
        continue
    bar = GetScalarBar(lut, view)
    if bar.Visibility:
        points = list(lut.RGBPoints)
        bars.append(
            {
                "array": str(rep.ColorArrayName[1]),
                "title": str(bar.Title),
                "location": str(bar.WindowLocation).strip("'"),
                "range": [points[0], points[-4]] if points else None,
            }
        )
found["scalar_bars"] = bars
with open(report, "w") as fh:
    json.dump(found, fh)
