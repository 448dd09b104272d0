"""A tour of the Python package: the paper's cell and a random cell, every method.

    pip install ./python            # once, from the repository
    python examples/python_tour.py  # prints a table; with matplotlib, writes tour.png

Small discretizations keep it to a minute or two; the full ones are the command line's
defaults (drop the settings below).
"""

import math

import demhom

CONTRASTS = [0.01, 0.1, 1, 10, 100]
# Coarse but converging settings of each method (the names of the command line).
SETTINGS = {
    "dem": {"particles": 2000},
    "fem": {"mesh_n": 100},
    "fem-periodic": {"mesh_n": 100},
    "fft": {"resolution": 256},
}

cells = {
    "paper cell": demhom.paper_cell(),
    "random cell": demhom.random_cell(0.4, fibres=12, min_gap=0.2, seed=3),
}

results = []
for cell_name, cell in cells.items():
    for method in demhom.methods():
        if "thermal" not in method["problems"]:
            continue
        settings = dict(SETTINGS.get(method["id"], {}))
        if method["id"] == "dem" and cell_name == "random cell":
            settings["boundary"] = "periodic"  # fibres cross the periodic cell's edges
        try:
            lines = demhom.solve("thermal", method["id"], CONTRASTS, cell, **settings)
        except ValueError as refused:  # e.g. the exact array solutions on a random cell
            print(f"{cell_name:12} {method['id']:13} not for this cell: {refused}")
            continue
        for line in lines:
            results.append({"cell": cell_name, **line})

print(f"\n{'cell':12} {'method':13} " + " ".join(f"c={c:<8g}" for c in CONTRASTS))
for cell_name in cells:
    for method in dict.fromkeys(r["method"] for r in results if r["cell"] == cell_name):
        values = {r["contrast"]: r["value"] for r in results if (r["cell"], r["method"]) == (cell_name, method)}
        print(f"{cell_name:12} {method:13} " + " ".join(f"{values.get(c, math.nan):<10.5f}" for c in CONTRASTS))

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("\n(matplotlib is not installed: no figure)")
else:
    figure, axes = plt.subplots(1, len(cells), figsize=(11, 4), sharey=True)
    for axis, cell_name in zip(axes, cells):
        for method in dict.fromkeys(r["method"] for r in results if r["cell"] == cell_name):
            rows = [r for r in results if (r["cell"], r["method"]) == (cell_name, method)]
            axis.plot([r["contrast"] for r in rows], [r["value"] for r in rows], marker="o", label=method)
        axis.set_xscale("log")
        axis.set_xlabel("contrast lambda_i / lambda_m")
        axis.set_title(f"{cell_name}, f = {cells[cell_name].fraction:.3f}")
    axes[0].set_ylabel("lambda* / lambda_m")
    axes[-1].legend(fontsize=8)
    figure.tight_layout()
    figure.savefig("tour.png", dpi=120)
    print("\nwrote tour.png")
