"""Dumps in the structure of detectron2's `apply_net.py dump`, made without detectron2 (issue 19).

    /usr/bin/python3 make_densepose_dumps.py OUTDIR            the cases below, manifest.json
    /usr/bin/python3 make_densepose_dumps.py --from-npy DIR DUMP  one box per IUV (.npy) in DIR

Stand-in classes with detectron2's module and class names make the pickles hold the same class
references a real dump holds. Each case lists its frames (40 x 30; the test writes them) and,
per --person, the full-frame IUV (H x W x 3 float32) each frame must get, pasted here by the rule
detectron2's visualizers follow: the chart at the box's corner truncated to integers, clipped.
Which detection is the person is set by how each case is built, not computed.
"""

import dataclasses
import json
import os
import pickle
import sys
import types
import zipfile
from typing import Optional

import numpy as np
import torch

W, H = 40, 30


def _module(name):
    m = types.ModuleType(name)
    sys.modules[name] = m
    return m


_module("densepose").structures = _module("densepose.structures")
_charts = _module("densepose.structures.chart_result")
sys.modules["densepose.structures"].chart_result = _charts


@dataclasses.dataclass
class DensePoseChartResultWithConfidences:
    labels: torch.Tensor
    uv: torch.Tensor
    sigma_1: Optional[torch.Tensor] = None
    sigma_2: Optional[torch.Tensor] = None
    kappa_u: Optional[torch.Tensor] = None
    kappa_v: Optional[torch.Tensor] = None
    fine_segm_confidence: Optional[torch.Tensor] = None
    coarse_segm_confidence: Optional[torch.Tensor] = None


@dataclasses.dataclass
class DensePoseChartResultQuantized:  # a real detectron2 class a dump does not hold
    labels_uv_uint8: torch.Tensor


for cls in (DensePoseChartResultWithConfidences, DensePoseChartResultQuantized):
    cls.__module__ = _charts.__name__
    cls.__qualname__ = cls.__name__
    setattr(_charts, cls.__name__, cls)


class Planted:
    """Loading runs `touch PATH` if the loader trusts the pickle."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (os.system, (f"touch {self.path}",))


rng = np.random.default_rng(19)


def detection(box, score):
    """A chart of the size detectron2 gives the box: labels and U, V (0 where the label is 0)."""
    x0, y0, x1, y1 = box
    w, h = max(int(x1 - x0), 1), max(int(y1 - y0), 1)
    labels = rng.integers(0, 25, size=(h, w))
    uv = rng.random((2, h, w), dtype=np.float32)
    uv[:, labels == 0] = 0
    return {"box": box, "score": score,
            "result": DensePoseChartResultWithConfidences(labels=torch.from_numpy(labels), uv=torch.from_numpy(uv))}


def entry(name, detections):
    e = {"file_name": f"/data/images/{name}.png", "scores": torch.tensor([d["score"] for d in detections]),
         "pred_boxes_XYXY": torch.tensor([d["box"] for d in detections], dtype=torch.float32).reshape(-1, 4),
         "pred_densepose": [d["result"] for d in detections]}
    return e


def pasted(d):
    """The full-frame IUV of one detection."""
    out = np.zeros((H, W, 3), np.float32)
    if d is None:
        return out
    r = d["result"]
    labels, uv = r.labels.numpy(), r.uv.numpy()
    h, w = labels.shape
    x, y = int(float(d["box"][0])), int(float(d["box"][1]))  # int() truncates, as box.long()
    for yy in range(h):
        for xx in range(w):
            fy, fx = y + yy, x + xx
            if 0 <= fy < H and 0 <= fx < W and labels[yy, xx] > 0:
                out[fy, fx] = (labels[yy, xx], uv[0, yy, xx], uv[1, yy, xx])
    return out


def write_case(outdir, name, frames, persons, save):
    """frames: [(frame name, [detections])]; persons: {--person: [picked detection or None per frame]}."""
    dump = os.path.join(outdir, name + (".pkl" if save is pickle.dump else ".pt"))
    with open(dump, "wb") as f:
        save([entry(n, ds) for n, ds in frames], f)
    expected = {}
    for mode, picks in persons.items():
        folder = os.path.join(outdir, f"{name}-expected-{mode}")
        os.makedirs(folder, exist_ok=True)
        for (frame, _), d in zip(frames, picks):
            np.save(os.path.join(folder, frame + ".npy"), pasted(d))
        expected[mode] = folder
    return {"dump": dump, "frames": [n for n, _ in frames], "width": W, "height": H, "expected": expected}


def cases(outdir):
    os.makedirs(outdir, exist_ok=True)
    out = []
    # One person: inside, across the right and bottom border, across the left and top (a box
    # starting at negative coordinates), fractional corners, and an image with no detection.
    inside = detection([3.7, 2.2, 20.9, 25.0], 0.99)
    right = detection([30.5, 12.0, 47.25, 36.8], 0.97)
    left = detection([-2.6, -1.2, 9.9, 10.5], 0.9)
    one = [("a0", [inside]), ("a1", [right]), ("a2", [left]), ("a3", [])]
    out.append(write_case(outdir, "one", one, {"largest": [inside, right, left, None]}, torch.save))
    # The same as a plain pickle (detectron2 before 2021 wrote pickle.dump).
    out.append(write_case(outdir, "legacy", one, {"largest": [inside, right, left, None]}, pickle.dump))
    # Several persons. b0: A is the largest box, B the best score. b1: B has grown larger than A,
    # but A overlaps the A of b0, so "largest" follows A. b2: no detection; b3: A again, after the
    # gap, as the only one overlapping b1's A. Index 1 is the second detection of each image.
    a0, b0 = detection([2.0, 2.0, 22.0, 26.0], 0.8), detection([18.0, 5.0, 34.0, 20.0], 0.95)
    a1, b1 = detection([3.0, 3.0, 21.0, 25.0], 0.7), detection([16.0, 0.0, 39.0, 29.0], 0.96)
    c1 = detection([30.0, 20.0, 40.0, 30.0], 0.5)
    a3, b3 = detection([4.0, 2.0, 22.0, 26.0], 0.6), detection([25.0, 1.0, 40.0, 29.5], 0.9)
    several = [("b0", [b0, a0]), ("b1", [b1, a1, c1]), ("b2", []), ("b3", [b3, a3])]
    out.append(write_case(outdir, "several", several,
                          {"largest": [a0, a1, None, a3], "best": [b0, b1, None, b3], "1": [a0, a1, None, a3],
                           "2": [None, c1, None, None]}, torch.save))
    # Refused: a pickle whose loading runs a command (torch.save and plain), and a class a dump
    # does not hold.
    planted = os.path.join(outdir, "PLANTED")
    for name, save in (("planted", torch.save), ("planted-plain", pickle.dump)):
        with open(os.path.join(outdir, name + ".pkl"), "wb") as f:
            save([{"file_name": "a0.png", "scores": torch.zeros(0), "pred_densepose": Planted(planted)}], f)
    with open(os.path.join(outdir, "quantized.pkl"), "wb") as f:
        torch.save([{"file_name": "a0.png", "scores": torch.ones(1), "pred_boxes_XYXY": torch.zeros(1, 4),
                     "pred_densepose": [DensePoseChartResultQuantized(torch.zeros(3, 2, 2, dtype=torch.uint8))]}], f)
    hostile(outdir)
    with open(os.path.join(outdir, "manifest.json"), "w") as f:
        json.dump({"cases": out, "planted": planted, "refused": ["planted.pkl", "planted-plain.pkl", "quantized.pkl"]},
                  f, indent=1)


def rezipped(path):
    """A torch.save archive rewritten with every member deflated (torch stores them as they are)."""
    with zipfile.ZipFile(path) as z:
        members = [(i.filename, z.read(i.filename)) for i in z.infolist()]
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members:
            z.writestr(name, data)
    return path


def broken_deflate(path, member):
    """Makes the first block of the deflated member whose name ends with `member` one of the
    reserved type (BTYPE 11), which zlib refuses."""
    with zipfile.ZipFile(path) as z:
        info = next(i for i in z.infolist() if i.filename.endswith(member))
    with open(path, "r+b") as f:
        f.seek(info.header_offset + 26)
        name_length, extra_length = int.from_bytes(f.read(2), "little"), int.from_bytes(f.read(2), "little")
        f.seek(info.header_offset + 30 + name_length + extra_length)
        f.write(b"\x07")


def hostile(outdir):
    """Small files that claim large sizes or nest deeply (issue 39 item 4), each to be refused in
    one line without the reader growing past its memory."""
    def save(name, labels, uv, box):
        with open(os.path.join(outdir, name), "wb") as f:
            torch.save([entry("a0", [{"box": box, "score": 1.0, "result": DensePoseChartResultWithConfidences(
                labels=labels, uv=uv)}])], f)
        return os.path.join(outdir, name)

    # 30000 x 30000 from one element: a stride-0 view, 14 GiB once copied, in a file of 1.5 KiB.
    n = 30000
    save("expanded.pt", torch.zeros(1, 1, dtype=torch.long).expand(n, n), torch.zeros(2, 1, 1).expand(2, n, n),
         [0.0, 0.0, float(n), float(n)])
    # 64 MiB of zeros deflated to some 70 KiB.
    n = 2048
    rezipped(save("inflated.pt", torch.zeros(n, n, dtype=torch.long), torch.zeros(2, n, n), [0.0, 0.0, n, n]))
    # A deflated member whose bytes are broken: zlib's error, not a traceback.
    small = detection([3.0, 2.0, 20.0, 25.0], 0.9)["result"]
    broken_deflate(rezipped(save("corrupt.pt", small.labels, small.uv, [3.0, 2.0, 20.0, 25.0])), "data.pkl")
    # A 0 x 0 chart, which detectron2 never makes.
    save("empty-chart.pt", torch.zeros(0, 0, dtype=torch.long), torch.zeros(2, 0, 0), [3.0, 2.0, 3.0, 2.0])
    # A legacy storage whose bytes hold a legacy storage, 2000 deep.
    deep = pickle.dumps(1, protocol=2)
    for _ in range(2000):
        deep = (b"\x80\x02ctorch.storage\n_load_from_bytes\nB" + len(deep).to_bytes(4, "little") + deep + b"\x85R.")
    with open(os.path.join(outdir, "deep.pkl"), "wb") as f:
        f.write(deep)


def from_npy(folder, dump):
    """A dump of the IUVs in `folder` (H x W x 3 .npy): one detection per frame, its box the
    bounding box of the IUV's parts, as a DensePose model would crop the person."""
    images = []
    for name in sorted(os.listdir(folder)):
        if not name.endswith(".npy"):
            continue
        iuv = np.load(os.path.join(folder, name))
        ys, xs = np.nonzero(iuv[..., 0] > 0)
        detections = []
        if len(ys):
            y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
            crop = iuv[y0:y1, x0:x1]
            result = DensePoseChartResultWithConfidences(
                labels=torch.from_numpy(crop[..., 0].astype(np.int64)),
                uv=torch.from_numpy(np.ascontiguousarray(crop[..., 1:].transpose(2, 0, 1))))
            detections.append({"box": [float(x0), float(y0), float(x1), float(y1)], "score": 1.0, "result": result})
        images.append(entry(name[:-4], detections))
    with open(dump, "wb") as f:
        torch.save(images, f)


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--from-npy":
        from_npy(sys.argv[2], sys.argv[3])
    elif len(sys.argv) == 2:
        cases(sys.argv[1])
    else:
        sys.exit(__doc__)
