#!/usr/bin/env python3
"""Scores person masks against the truth: intersection over union (mean and worst frame) and the
boundary F-score at 2 px (precision and recall of outline pixels within 2 px of the other's).

  score.py TRUTH_DIR NAME=MASK_DIR ... [--iuv IUV_DIR]
--iuv: the DensePose support's own row first, and for every other row the frames whose IoU is
below the support's (the floor a mask must never go under).
"""
import argparse
import os
import re

import cv2
import numpy as np


def iou(a, b):
    return (a & b).sum() / max(1, (a | b).sum())


def boundary_f(a, b, tol=2):
    def outline(m):
        m = m.astype(np.uint8)
        return (m - cv2.erode(m, np.ones((3, 3), np.uint8))) > 0
    ea, eb = outline(a), outline(b)
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * tol + 1, 2 * tol + 1))
    near_a = cv2.dilate(ea.astype(np.uint8), disk) > 0
    near_b = cv2.dilate(eb.astype(np.uint8), disk) > 0
    precision = (ea & near_b).sum() / max(1, ea.sum())
    recall = (eb & near_a).sum() / max(1, eb.sum())
    return 2 * precision * recall / max(1e-9, precision + recall)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('truth')
    ap.add_argument('masks', nargs='+')
    ap.add_argument('--iuv')
    args = ap.parse_args()
    names = sorted((f[:-4] for f in os.listdir(args.truth) if f.endswith('.png')),
                   key=lambda s: [int(t) if t.isdigit() else t for t in re.split(r'(\d+)', s)])
    truth = {n: cv2.imread(os.path.join(args.truth, n + '.png'), cv2.IMREAD_GRAYSCALE) > 0 for n in names}
    rows = []
    if args.iuv:
        rows.append(('DensePose support', {n: cv2.imread(os.path.join(args.iuv, n + '_IUV.png'))[..., 0] > 0
                                           for n in names}))
    for spec in args.masks:
        label, folder = spec.split('=', 1)
        rows.append((label, {n: cv2.imread(os.path.join(folder, n + '.png'), cv2.IMREAD_GRAYSCALE) > 0
                             for n in names}))
    print('| masks | IoU mean | IoU worst frame | boundary F (2 px) | frames below the support |')
    print('|---|---|---|---|---|')
    floor = [iou(rows[0][1][n], truth[n]) for n in names] if args.iuv else None
    for k, (label, masks) in enumerate(rows):
        ious = [iou(masks[n], truth[n]) for n in names]
        fs = [boundary_f(masks[n], truth[n]) for n in names]
        worst = names[int(np.argmin(ious))]
        below = '-' if floor is None or (args.iuv and k == 0) else str(sum(a < b for a, b in zip(ious, floor)))
        print(f'| {label} | {np.mean(ious):.3f} | {np.min(ious):.3f} ({worst}) | {np.mean(fs):.3f} | {below} |')


if __name__ == '__main__':
    main()
