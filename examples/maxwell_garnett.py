#!/usr/bin/env python3
"""An external demhom method: the 2D Maxwell-Garnett (Hashin) conductivity.

Reads one case as a JSON object on stdin (demhom external-method protocol, version 1)
and writes {"value": k*/k_m} on stdout, where

    k*/k_m = (c + 1 + f (c - 1)) / (c + 1 - f (c - 1)),

c = k_i / k_m the contrast and f the fibre area fraction of the cell: the circles'
areas over Lx Ly, or the share of inclusion pixels (label 1) of an image. Thermal
problem only; Python standard library only. Errors go to stderr with exit code 1.
"""

import json
import math
import sys


def fraction(cell):
    """Fibre area fraction of the request's cell."""
    geometry = cell["geometry"]
    area = geometry["lx"] * geometry["ly"]
    phases = geometry.get("phases", geometry)
    if "circles" in phases:
        return sum(math.pi * c["radius"] ** 2 for c in phases["circles"]) / area
    if "image" in phases:
        labels = phases["image"]["labels"]
        return sum(1 for v in labels if v == 1) / len(labels)
    raise ValueError("the cell has neither circles nor an image")


def conductivity(c, f):
    """Normalized Maxwell-Garnett conductivity; c may be math.inf (perfect conductor)."""
    if math.isinf(c):
        return (1.0 + f) / (1.0 - f)
    return (c + 1.0 + f * (c - 1.0)) / (c + 1.0 - f * (c - 1.0))


def main():
    request = json.load(sys.stdin)
    if request.get("protocol") != 1:
        raise ValueError("unsupported protocol %r" % request.get("protocol"))
    if request["problem"] != "thermal":
        raise ValueError("Maxwell-Garnett answers the thermal problem only")
    contrast = request["contrast"]
    c = math.inf if contrast == "inf" else float(contrast)
    f = fraction(request["cell"])
    json.dump({"value": conductivity(c, f), "diagnostics": {"fraction": f}}, sys.stdout)


if __name__ == "__main__":
    try:
        main()
    except Exception as error:  # every failure is a message and a non-zero exit
        print("maxwell_garnett.py: %s" % error, file=sys.stderr)
        sys.exit(1)
