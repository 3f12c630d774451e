#!/usr/bin/env python3
"""Writes the harnesses' seed corpus, small valid (and a few nearly valid) files of each format,
into tests/fuzz/corpus/<reader>/ (committed; rerun after changing a format). Standard library only."""
import json
import os
import struct
import sys
import zlib

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")


def png(width, height, pixel, color_type=2, depth=8):
    """A PNG of `pixel(x, y)` -> tuple of samples (RGB for type 2, RGBA 6, gray 0)."""
    def chunk(tag, body):
        return struct.pack(">I", len(body)) + tag + body + struct.pack(">I", zlib.crc32(tag + body) & 0xFFFFFFFF)
    fmt = ">H" if depth == 16 else ">B"
    raw = b""
    for y in range(height):
        raw += b"\0" + b"".join(struct.pack(fmt, s) for x in range(width) for s in pixel(x, y))
    ihdr = struct.pack(">IIBBBBB", width, height, depth, color_type, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


def npy(shape, values, descr="<f4", fortran=False, version=1):
    header = "{'descr': '%s', 'fortran_order': %s, 'shape': (%s), }" % (
        descr, fortran, ", ".join(str(s) for s in shape))
    lead = 10 if version == 1 else 12
    header += " " * ((64 - (lead + len(header) + 1) % 64) % 64) + "\n"
    size = struct.pack("<H", len(header)) if version == 1 else struct.pack("<I", len(header))
    return b"\x93NUMPY" + bytes([version, 0]) + size + header.encode() + struct.pack("<%df" % len(values), *values)


def flo(width, height):
    data = [0.25 * (x - y) if c == 0 else 0.5 * y for y in range(height) for x in range(width) for c in range(2)]
    return b"PIEH" + struct.pack("<ii", width, height) + struct.pack("<%df" % len(data), *data)


def safetensors(tensors, metadata=None):
    header, blob = {}, b""
    for name in sorted(tensors):
        shape, values = tensors[name]
        data = struct.pack("<%df" % len(values), *values)
        header[name] = {"dtype": "F32", "shape": shape, "data_offsets": [len(blob), len(blob) + len(data)]}
        blob += data
    if metadata:
        header["__metadata__"] = metadata
    text = json.dumps(header, separators=(",", ":"))
    text += " " * ((8 - len(text) % 8) % 8)
    return struct.pack("<Q", len(text)) + text.encode() + blob


def iuv_pixel(x, y):  # on disk R = V, G = U, B = I
    part = (x + 2 * y) % 25
    return (0, 0, 0) if part == 0 else ((40 * y) % 256, (60 * x) % 256, part)


def main():
    files = {
        "iuv_png": {
            "iuv_4x3.png": png(4, 3, iuv_pixel),
            "iuv_1x1.png": png(1, 1, lambda x, y: (10, 20, 24)),
            "iuv_rgba.png": png(2, 2, lambda x, y: (10, 20, 3, 255), color_type=6),
            "iuv_gray.png": png(2, 2, lambda x, y: (7,), color_type=0),
            "iuv_16bit.png": png(2, 1, lambda x, y: (1000, 2000, 3), depth=16),
        },
        "atlas": {
            "densepose_n2.png": png(8, 12, lambda x, y: (x * 30, y * 20, 100, 255 if x % 3 else 0), color_type=6),
            "single_chart_bgr.png": png(4, 4, lambda x, y: (x * 60, y * 60, 9)),
            "bad_layout.png": png(5, 3, lambda x, y: (1, 2, 3, 128), color_type=6),
        },
        "npy": {
            "iuv_v1.npy": npy((2, 3, 3), [v for i in range(6) for v in (i % 25, 0.1 * i, 1 - 0.1 * i)]),
            "iuv_v2.npy": npy((1, 2, 3), [3, 0.5, 0.25, 0, 0, 0], version=2),
            "iuv_v3.npy": npy((1, 1, 3), [24, 1.0, 0.0], version=3),
            "fortran.npy": npy((1, 1, 3), [1, 0.5, 0.5], fortran=True),
            "float64.npy": npy((1, 1, 3), [1, 0.5], descr="<f8"),
        },
        "flo": {
            "flow_3x2.flo": flo(3, 2),
            "flow_1x1.flo": flo(1, 1),
        },
        "checkpoint": {
            "two_tensors.safetensors": safetensors(
                {"conv.weight": ([2, 1, 1, 2], [0.5, -1, 2, 0.25]), "conv.bias": ([2], [0, 1])},
                {"preset": "cpu", "step": "3"}),
            "scalar.safetensors": safetensors({"step": ([], [7.0])}),
            "empty_tensor.safetensors": safetensors({"none": ([0, 3], [])}),
        },
        "run_config": {
            "readme.json": json.dumps({
                "input": {"frames": "ubc/frames", "iuv": "ubc/iuv", "background": "white"},
                "optimize": {"steps": 200}, "relocate": {"reference_check": 1},
                "report": {"retexture": "texture_grid.png"}}),
            "synth.json": json.dumps({"input": {"synth": True}, "synth": {"frames": 4, "width": 64, "height": 64, "garment": "dress"},
                                      "tile": 16, "extend": {}, "train": {"enabled": False}}),
            "flat_keys.json": json.dumps({"input.synth": True, "optimize.image_weight": 0.5, "report.fps": 30}),
        },
    }
    for reader, named in files.items():
        folder = os.path.join(ROOT, reader)
        os.makedirs(folder, exist_ok=True)
        for name, data in named.items():
            with open(os.path.join(folder, name), "wb") as f:
                f.write(data if isinstance(data, bytes) else data.encode())
    print("corpus: %d files in %s" % (sum(len(n) for n in files.values()), ROOT), file=sys.stderr)


if __name__ == "__main__":
    main()
