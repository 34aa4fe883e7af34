"""Open .xdmf files with ParaView's three XDMF readers; print what each one sees.

Run with ParaView's batch interpreter, built-in (needs a display: ``xvfb-run -a``)::

    xvfb-run -a pvbatch tests/paraview/check_xdmf.py OUT/mech.xdmf OUT/flow.xdmf ...

For every file and every reader -- ``XDMFReader`` (the legacy XDMF 2 reader),
``Xdmf3ReaderS`` and ``Xdmf3ReaderT`` -- it loads every time step and prints one
line ``XDMFCHECK <json>``, the JSON ``{"file", "reader", "times", "blocks"}`` where ``blocks`` maps each leaf
block's name to ``{"points", "cells", "point": {array: [components, [sum per time]]},
"cell": {...}}``, and errors the reader wrote. It judges nothing:
tests/test_xdmf_paraview.py compares those numbers with the HDF5 datasets.
A short human summary per (file, reader) goes to stderr.
"""

import json
import sys

from paraview.simple import Delete, Xdmf3ReaderS, Xdmf3ReaderT, XDMFReader

READERS = {
    "XDMFReader": lambda f: XDMFReader(FileNames=[f]),
    "Xdmf3ReaderS": lambda f: Xdmf3ReaderS(FileName=[f]),
    "Xdmf3ReaderT": lambda f: Xdmf3ReaderT(FileName=[f]),
}


def _leaves(obj, name, out):
    if obj is None:
        return
    if obj.IsA("vtkMultiBlockDataSet"):
        for i in range(obj.GetNumberOfBlocks()):
            md = obj.GetMetaData(i)
            key = md.Get(obj.NAME()) if md is not None and md.Has(obj.NAME()) else str(i)
            _leaves(obj.GetBlock(i), key, out)
        return
    if obj.IsA("vtkMultiPieceDataSet"):
        n = obj.GetNumberOfPieces()
        for i in range(n):
            _leaves(obj.GetPiece(i), name if n == 1 else f"{name}/{i}", out)
        return
    out.append((name, obj))


def _arrays(data):
    res = {}
    for i in range(data.GetNumberOfArrays()):
        a = data.GetArray(i)
        if a is None:
            continue
        n = a.GetNumberOfTuples() * a.GetNumberOfComponents()
        s = 0.0
        for j in range(n):
            s += a.GetValue(j)
        res[a.GetName()] = [a.GetNumberOfComponents(), s]
    return res


def _select_all(reader):
    for prop in ("PointArrayStatus", "CellArrayStatus", "PointArrays", "CellArrays"):
        if prop in reader.ListProperties():
            p = reader.GetProperty(prop)
            avail = reader.GetProperty(prop + "Info") if prop.endswith("Status") else None
            names = list(avail)[::2] if avail is not None else list(p.Available)
            if names:
                reader.SetPropertyWithName(prop, names)


def check(path, reader_name):
    reader = READERS[reader_name](path)
    _select_all(reader)
    times = list(reader.TimestepValues) if reader.TimestepValues else []
    blocks = {}
    for t in times or [None]:
        if t is None:
            reader.UpdatePipeline()
        else:
            reader.UpdatePipeline(time=t)
        # the reader's own output (pvbatch runs built-in): servermanager.Fetch handed
        # an empty grid back from the Xdmf3 readers' first time step (ParaView 5.11)
        data = reader.GetClientSideObject().GetOutputDataObject(0)
        leaves = []
        _leaves(data, "", leaves)
        for name, obj in leaves:
            b = blocks.setdefault(
                name,
                {
                    "points": obj.GetNumberOfPoints(),
                    "cells": obj.GetNumberOfCells(),
                    "point": {},
                    "cell": {},
                },
            )
            for center, d in (("point", obj.GetPointData()), ("cell", obj.GetCellData())):
                for arr, (nc, s) in _arrays(d).items():
                    b[center].setdefault(arr, [nc, []])[1].append(s)
    Delete(reader)
    return {"file": path, "reader": reader_name, "times": times, "blocks": blocks}


def main(paths):
    for path in paths:
        for name in READERS:
            res = check(path, name)
            print("XDMFCHECK " + json.dumps(res), flush=True)
            arrays = sorted(
                f"{b}/{a}[{v[0]}]"
                for b, blk in res["blocks"].items()
                for c in ("point", "cell")
                for a, v in blk[c].items()
            )
            print(
                f"{path} {name}: {len(res['times'])} times, {len(res['blocks'])} blocks, "
                f"arrays: {' '.join(arrays) or 'NONE'}",
                file=sys.stderr,
                flush=True,
            )


if __name__ == "__main__":
    main(sys.argv[1:])
