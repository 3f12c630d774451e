"""Reads a detectron2 DensePose `apply_net.py dump` file without detectron2 and without trusting it.

`tuv import densepose` runs this module with /usr/bin/python3; it needs numpy only:

    python3 densepose_dump.py DUMP.pkl OUTDIR [MEMORY_BYTES MEMORY_SOURCE]

A dump is a list with one dict per image: file_name, scores (N), pred_boxes_XYXY (N x 4) and
pred_densepose, one DensePoseChartResultWithConfidences per detection with `labels` (the part of
each pixel of the box, H x W) and `uv` (2 x H x W, floats in [0, 1]). detectron2 writes it with
torch.save (a zip archive) since 2021 and with pickle.dump before; both are read here.

A pickle can run any code while it loads, so nothing here calls plain pickle.load, nor torch.load
(which unpickles with no restriction unless weights_only, and that refuses detectron2's classes):
the unpickler maps the few classes a dump holds onto local stand-ins, rebuilds tensors as numpy
arrays from the storages' bytes, and refuses every other class by name.

A small file can also claim a huge size: a stride-0 view expanded to 30000 x 30000, a zip member
that inflates to gigabytes, one storage read many times. So an archive's members must be stored
(torch.save never compresses them), legacy storages hold no storages of their own, and every
storage and tensor is counted before it is made (_Budget): the storages may hold no more than the
file does, the tensors no more than twice their storages, and all of it no more than the memory
tuv allows (MEMORY, from MemAvailable, the cgroup or TUV_MEMORY_LIMIT).

Writes OUTDIR/dump.json, {"images": [{"file_name", "detections": [{"score", "box", "chart"}]}]},
and per detection a box-sized IUV (H x W x 3 float32: part, U, V; the project's .npy layout) named
by "chart". Exits 2 with one line on stderr for a file it refuses.
"""

import collections
import functools
import io
import json
import os
import pickle
import sys
import zipfile
import zlib

try:
    import numpy as np
except ImportError:
    print(f"{sys.executable} cannot import numpy: install python3-numpy (Debian)", file=sys.stderr)
    sys.exit(3)


class RefusedDump(Exception):
    pass


def _bytes(n):
    for unit, size in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= size:
            return f"{n / size:.1f} {unit}"
    return f"{n} B"


class _Budget:
    """What reading the dump holds: its storages and tensors, each counted before it is made."""

    TENSORS_PER_STORAGE = 2  # a dump's tensors view their storages once; slack for shared ones

    def __init__(self, file_bytes, memory=None, memory_source="allowed"):
        self.file_bytes, self.memory, self.memory_source = file_bytes, memory, memory_source
        self.storages = self.tensors = 0

    def storage(self, nbytes):
        if nbytes < 0:
            raise RefusedDump("a storage of a negative size")
        if self.storages + nbytes > self.file_bytes:
            raise RefusedDump(f"its storages claim {_bytes(self.storages + nbytes)} in a file of "
                              f"{_bytes(self.file_bytes)} (inflated or read twice; torch.save stores them as they are)")
        self.storages += nbytes
        self._fits()

    def tensor(self, shape, nbytes):
        if nbytes < 0:
            raise RefusedDump("a tensor of a negative size")
        if self.tensors + nbytes > self.TENSORS_PER_STORAGE * self.storages:
            raise RefusedDump(f"a {' x '.join(map(str, shape))} tensor ({_bytes(nbytes)}) where the storages hold "
                              f"{_bytes(self.storages)} in all: an expanded or repeated view, which a dump does not hold")
        self.tensors += nbytes
        self._fits()

    def _fits(self):
        if self.memory is not None and self.storages + self.tensors > self.memory:
            raise RefusedDump(f"reading it needs more than {_bytes(self.storages + self.tensors)}, beyond the "
                              f"{_bytes(self.memory)} of memory {self.memory_source}")


class ChartResult:
    """Stand-in for densepose.structures.chart_result.DensePoseChartResult[WithConfidences]."""

    def __setstate__(self, state):
        if isinstance(state, tuple) and len(state) == 2:  # (dict, slots) from some protocols
            state = state[0] or state[1]
        if not isinstance(state, dict):
            raise RefusedDump("a DensePose chart result with an unexpected state")
        self.__dict__.update(state)


class EmbeddingResult:
    """Stand-in for the CSE models' outputs, which have no parts and UVs: refused after loading."""

    def __setstate__(self, state):
        pass


class _Storage:
    """A torch storage type (torch.FloatStorage, ...) named in a pickle: its numpy dtype."""

    def __init__(self, dtype):
        self.dtype = np.dtype(dtype).newbyteorder("<")


_STORAGES = {name + "Storage": _Storage(dtype) for name, dtype in (
    ("Float", "f4"), ("Double", "f8"), ("Half", "f2"), ("Long", "i8"), ("Int", "i4"), ("Short", "i2"),
    ("Char", "i1"), ("Byte", "u1"), ("Bool", "?"))}


def _storage_ref(pid):
    """A persistent id ('storage', type, key, location, numel, ...): (dtype, key, numel)."""
    if not isinstance(pid, tuple) or len(pid) < 5 or pid[0] != "storage" or not isinstance(pid[1], _Storage):
        raise RefusedDump("a storage reference of an unexpected form")
    numel = int(pid[4])
    if numel < 0:
        raise RefusedDump("a storage of a negative size")
    return pid[1].dtype, str(pid[2]), numel


def _rebuild_tensor(budget, storage, offset, size, stride, *ignored):
    """torch._utils._rebuild_tensor_v2 over a numpy storage: the strided view, copied."""
    if not isinstance(storage, np.ndarray) or storage.ndim != 1:
        raise RefusedDump("a tensor without its storage")
    size, stride = tuple(int(v) for v in size), tuple(int(v) for v in stride)
    if len(size) != len(stride) or offset < 0 or any(v < 0 for v in size + stride):
        raise RefusedDump("a tensor of an impossible shape")
    last = offset + sum((n - 1) * s for n, s in zip(size, stride)) if all(size) else offset - 1
    if last >= storage.size:
        raise RefusedDump("a tensor beyond its storage")
    budget.tensor(size, int(np.prod(size, dtype=object)) * storage.itemsize)
    view = np.lib.stride_tricks.as_strided(storage[offset:], size, tuple(s * storage.itemsize for s in stride))
    return np.array(view)


def _load_from_bytes(budget, data):
    """torch.storage._load_from_bytes: a storage in torch's legacy (pre-zip) format, which a plain
    pickle of tensors holds. Read here rather than with torch.load, which unpickles it with no
    restriction."""
    if not isinstance(data, bytes):
        raise RefusedDump("a legacy storage without its bytes")
    budget.storage(len(data))  # a copy of bytes the file holds: counted, so nesting cannot multiply them
    f = io.BytesIO(data)
    for _ in range(3):  # magic number, protocol version, system info
        _RestrictedUnpickler(f, budget, inner=True).load()
    storages = {}

    def persistent_load(pid):
        dtype, key, numel = _storage_ref(pid)
        storages.setdefault(key, (dtype, numel))
        return key

    unpickler = _RestrictedUnpickler(f, budget, inner=True)
    unpickler.persistent_load = persistent_load
    key = unpickler.load()
    keys = _RestrictedUnpickler(f, budget, inner=True).load()
    arrays = {}
    for k in keys:
        if str(k) not in storages:
            raise RefusedDump("storage data of no storage")
        dtype, numel = storages[str(k)]
        count = np.frombuffer(f.read(8), "<i8")
        if count.size != 1 or int(count[0]) != numel:
            raise RefusedDump("a truncated storage")
        arrays[str(k)] = np.frombuffer(f.read(numel * dtype.itemsize), dtype, numel)
    if key not in arrays:
        raise RefusedDump("a storage without data")
    return arrays[key]


# (module, name) -> what the unpickler gives for it. Anything else is refused by name.
_DENSEPOSE = "densepose.structures.chart_result"
_CLASSES = {
    (_DENSEPOSE, "DensePoseChartResult"): ChartResult,
    (_DENSEPOSE, "DensePoseChartResultWithConfidences"): ChartResult,
    ("densepose.structures.cse", "DensePoseEmbeddingPredictorOutput"): EmbeddingResult,
    ("densepose.modeling.predictors.cse", "DensePoseEmbeddingPredictorOutput"): EmbeddingResult,
    ("torch._utils", "_rebuild_tensor_v2"): _rebuild_tensor,
    ("torch.storage", "_load_from_bytes"): _load_from_bytes,
    ("collections", "OrderedDict"): collections.OrderedDict,  # a tensor's (empty) backward hooks
}
_CLASSES.update({("torch", name): storage for name, storage in _STORAGES.items()})


_COUNTED = (_rebuild_tensor, _load_from_bytes)  # those that make arrays, given the budget first


class _RestrictedUnpickler(pickle.Unpickler):
    def __init__(self, file, budget, inner=False):
        super().__init__(file)
        self.budget, self.inner = budget, inner  # inner: a legacy storage's own pickles, which hold no tensors

    def find_class(self, module, name):
        target = _CLASSES.get((module, name))
        if target is None:
            raise RefusedDump(f"refusing to load class {module}.{name}: not part of a DensePose dump")
        if self.inner and target in _COUNTED:
            raise RefusedDump(f"a storage that holds a {name}: not part of a DensePose dump")
        return functools.partial(target, self.budget) if target in _COUNTED else target


def _load_archive(path, budget):
    """torch.save's zip archive: ARCHIVE/data.pkl, each storage's bytes in ARCHIVE/data/KEY."""
    with zipfile.ZipFile(path) as z:

        def member(name):  # its bytes, counted; stored as torch.save stores them, never inflated
            info = z.getinfo(name)
            if info.compress_type != zipfile.ZIP_STORED or info.compress_size != info.file_size:
                raise RefusedDump(f"{name} is compressed ({info.compress_size} bytes for {info.file_size}): "
                                  "torch.save stores its members as they are")
            budget.storage(info.file_size)
            return z.read(name)

        names = z.namelist()
        pickles = [n for n in names if n.endswith("/data.pkl") and n.count("/") == 1]
        if len(pickles) != 1:
            raise RefusedDump("a zip archive but not torch.save's (no ARCHIVE/data.pkl)")
        prefix = pickles[0][: -len("data.pkl")]
        if prefix + "byteorder" in names and member(prefix + "byteorder").strip() != b"little":
            raise RefusedDump("a big-endian archive")

        storages = {}  # key -> array: a storage named twice is read once

        def persistent_load(pid):
            dtype, key, numel = _storage_ref(pid)
            if key not in storages:
                data = member(f"{prefix}data/{key}")
                if len(data) < numel * dtype.itemsize:
                    raise RefusedDump("a truncated storage")
                storages[key] = np.frombuffer(data, dtype, numel)
            if storages[key].dtype != dtype or storages[key].size != numel:
                raise RefusedDump("one storage named with two types or sizes")
            return storages[key]

        unpickler = _RestrictedUnpickler(io.BytesIO(member(pickles[0])), budget)
        unpickler.persistent_load = persistent_load
        return unpickler.load()


def load_dump(path, memory=None, memory_source="allowed"):
    with open(path, "rb") as f:
        head = f.read(4)
    budget = _Budget(os.path.getsize(path), memory, memory_source)
    try:
        if head.startswith(b"PK"):
            return _load_archive(path, budget)
        with open(path, "rb") as f:
            return _RestrictedUnpickler(f, budget).load()
    except RefusedDump:
        raise
    except RecursionError:
        raise RefusedDump("not a readable DensePose dump (nested too deeply)")
    except (pickle.UnpicklingError, EOFError, zipfile.BadZipFile, zlib.error, ValueError, TypeError, AttributeError,
            IndexError, KeyError, OverflowError, MemoryError, RuntimeError, NotImplementedError) as e:
        detail = str(e).splitlines()[0] if str(e) else ""
        kind = "zlib.error" if isinstance(e, zlib.error) else type(e).__name__
        raise RefusedDump(f"not a readable DensePose dump ({kind}: {detail})")


def _tensor(value, what):
    if not isinstance(value, np.ndarray):
        raise RefusedDump(f"{what} is a {type(value).__name__}, not a tensor")
    return value


def _chart_iuv(r, what):
    """One detection's box-sized IUV (H x W x 3 float32), checked."""
    if not isinstance(r, ChartResult) or not hasattr(r, "labels") or not hasattr(r, "uv"):
        raise RefusedDump(f"{what}: not a chart result with labels and uv")
    labels, uv = _tensor(r.labels, f"{what}: labels"), _tensor(r.uv, f"{what}: uv")
    if labels.ndim != 2 or tuple(uv.shape) != (2,) + tuple(labels.shape):
        raise RefusedDump(f"{what}: labels {tuple(labels.shape)} and uv {tuple(uv.shape)} do not match "
                          "(expected H x W and 2 x H x W)")
    if labels.size == 0:
        raise RefusedDump(f"{what}: an empty {labels.shape[0]} x {labels.shape[1]} chart (detectron2's are 1 x 1 "
                          "at least)")
    if labels.dtype.kind not in "iub" or labels.size and (labels.min() < 0 or labels.max() > 24):
        raise RefusedDump(f"{what}: labels must be integer parts 0..24")
    uv = uv.astype(np.float32)
    if not np.isfinite(uv).all() or uv.size and (uv.min() < 0 or uv.max() > 1):
        raise RefusedDump(f"{what}: uv outside [0, 1]")
    return np.ascontiguousarray(np.stack([labels.astype(np.float32), uv[0], uv[1]], axis=-1), dtype=np.float32)


def _chart_results(entry, where):
    """An entry's chart results, boxes and scores, of matching counts."""
    results = entry.get("pred_densepose")
    if isinstance(results, tuple):  # (results, boxes_xywh) as the extractor returns them
        results = results[0]
    results = results or []
    if not isinstance(results, list):
        raise RefusedDump(f"{where}: pred_densepose is a {type(results).__name__}, not a list of chart results")
    if any(isinstance(r, EmbeddingResult) for r in results):
        raise RefusedDump(f"{where}: CSE (continuous surface embedding) results have no parts and UVs: "
                          "dump with an IUV (chart) model such as densepose_rcnn_R_50_FPN_s1x")
    n = len(results)
    boxes = _tensor(entry.get("pred_boxes_XYXY"), f"{where}: pred_boxes_XYXY") if n else np.zeros((0, 4))
    scores = _tensor(entry["scores"], f"{where}: scores") if "scores" in entry else np.ones(n)
    if tuple(boxes.shape) != (n, 4) or tuple(scores.shape) != (n,):
        raise RefusedDump(f"{where}: {n} chart results but boxes {tuple(boxes.shape)} and scores "
                          f"{tuple(scores.shape)}")
    return results, boxes, scores


def _charts(images, outdir):
    """The dump's entries as dump.json's images, writing each detection's box-sized IUV."""
    if not isinstance(images, list):
        raise RefusedDump(f"a dump is a list of per-image dicts, this holds a {type(images).__name__}")
    out = []
    for i, entry in enumerate(images):
        if not isinstance(entry, dict) or not isinstance(entry.get("file_name"), str):
            raise RefusedDump(f"entry {i}: not a dict with a file_name")
        where = f"entry {i} ({entry['file_name']})"
        results, boxes, scores = _chart_results(entry, where)
        detections = []
        for j, r in enumerate(results):
            box = [float(v) for v in boxes[j]]
            if not all(np.isfinite(box)) or box[2] < box[0] or box[3] < box[1]:
                raise RefusedDump(f"{where}, detection {j}: box {box} is not x0 <= x1, y0 <= y1")
            chart = f"{i}_{j}.npy"
            np.save(os.path.join(outdir, chart), _chart_iuv(r, f"{where}, detection {j}"))
            detections.append({"score": float(scores[j]), "box": box, "chart": chart})
        out.append({"file_name": entry["file_name"], "detections": detections})
    return out


def main(argv):
    if len(argv) not in (3, 5):
        print("usage: densepose_dump.py DUMP.pkl OUTDIR [MEMORY_BYTES MEMORY_SOURCE]", file=sys.stderr)
        return 2
    dump, outdir = argv[1], argv[2]
    memory, source = (int(argv[3]), argv[4]) if len(argv) == 5 else (None, "")
    try:
        images = _charts(load_dump(dump, memory, source), outdir)
    except RecursionError:
        print(f"{dump}: not a readable DensePose dump (nested too deeply)", file=sys.stderr)
        return 2
    except RefusedDump as e:
        print(f"{dump}: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"{dump}: {e.strerror or e}", file=sys.stderr)
        return 2
    with open(os.path.join(outdir, "dump.json"), "w") as f:
        json.dump({"images": images}, f)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
