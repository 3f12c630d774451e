#!/usr/bin/env python3
"""G's own silhouette (issue 41, acceptance 3) against the true person of a `tuv run --synth` run:
how much of the person G's part map covers and how much of it lies outside, and where it stops:
the person's pixels by their distance past frame t's raw support, and the share G covers in each.

  silhouette.py RUN OWN FIRST LAST [--picture OUT.png --frames K ...]

RUN: the `tuv run --synth` folder (RUN/synth/gt/iuv holds the true I, U, V; RUN/synth/iuv the raw
IUV G saw; RUN/relocate P^f). OWN: `tuv infer --model M --iuv RUN/synth/iuv --out OWN
--temporal-mean 0`, without --frames, so that the silhouette is G's own. FIRST, LAST: the frames
measured (frameK names). --picture: for each of --frames, the frame, then the raw support, P^f
and G against the truth (green: covered, red: missed, blue: outside the person).
Needs Debian's python3-opencv and python3-numpy (for /usr/bin/python3).
"""
import argparse
import os
import sys

import cv2
import numpy as np

# Distance bands past frame t's raw support (pixels; the first band is the support itself).
BANDS = [('on the support', 0.5), ('1-2 px', 2.5), ('3-4 px', 4.5), ('5-8 px', 8.5), ('9-14 px', 14.5),
         ('15+ px', np.inf)]


def need(path):
    if not os.path.isfile(path):
        sys.exit(f'silhouette.py: {path}: missing (RUN must be a `tuv run --synth` folder, OWN a `tuv infer` output)')
    return path


def frame_masks(run, own, k):
    truth = np.load(need(f'{run}/synth/gt/iuv/frame{k}.npy'))[..., 0] > 0
    raw = cv2.imread(need(f'{run}/synth/iuv/frame{k}_IUV.png'))[..., 0] > 0  # on disk B = I
    own_parts = np.load(need(f'{own}/frame{k}.npy'))[..., 0] > 0
    if not truth.shape == raw.shape == own_parts.shape:
        sys.exit(f'silhouette.py: frame{k}: the truth, the raw IUV and G\'s output differ in size')
    return truth, raw, own_parts


def measure(run, own, frames):
    person = covered = outside = mine = raw_covered = 0
    band_person, band_covered = np.zeros(len(BANDS)), np.zeros(len(BANDS))
    for k in frames:
        truth, raw, g = frame_masks(run, own, k)
        past = cv2.distanceTransform((~raw).astype(np.uint8), cv2.DIST_L2, 3)
        band = np.digitize(past, [edge for _, edge in BANDS[:-1]])
        person += truth.sum()
        covered += (g & truth).sum()
        mine += g.sum()
        outside += (g & ~truth).sum()
        raw_covered += (raw & truth).sum()
        for b in range(len(BANDS)):
            band_person[b] += (truth & (band == b)).sum()
            band_covered[b] += (truth & g & (band == b)).sum()
    if person == 0:
        sys.exit(f'silhouette.py: frames {frames[0]}-{frames[-1]}: the truth has no person in them')
    print(f'frames {frames[0]}-{frames[-1]}: G covers {100 * covered / person:.1f} % of the person, '
          f'{100 * outside / max(1, mine):.1f} % of its pixels outside it; the raw IUV covers '
          f'{100 * raw_covered / person:.1f} %')
    print('| past the raw support | share of the person | G covers |')
    print('|---|---|---|')
    for b, (name, _) in enumerate(BANDS):
        print(f'| {name} | {100 * band_person[b] / person:.1f} % | {100 * band_covered[b] / max(1, band_person[b]):.0f} % |')


def picture(run, own, frames, out):
    def against(truth, m):
        v = np.zeros(truth.shape + (3,), np.uint8)
        v[truth & m] = (0, 160, 0)
        v[truth & ~m] = (0, 0, 255)
        v[m & ~truth] = (255, 80, 0)
        return v
    rows = []
    for k in frames:
        truth, raw, g = frame_masks(run, own, k)
        relocated = np.load(need(f'{run}/relocate/frame{k}.npy'))[..., 0] > 0
        image = cv2.imread(need(f'{run}/synth/frames/frame{k}.png'))
        panels = [image, against(truth, raw), against(truth, relocated), against(truth, g)]
        for p, label in zip(panels, [f'frame{k}', 'raw IUV', 'P^f', 'G']):
            cv2.putText(p, label, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (128, 128, 128), 1, cv2.LINE_AA)
        rows.append(np.hstack(panels))
    cv2.imwrite(out, np.vstack(rows))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('run')
    ap.add_argument('own')
    ap.add_argument('first', type=int)
    ap.add_argument('last', type=int)
    ap.add_argument('--picture')
    ap.add_argument('--frames', type=int, nargs='+')
    args = ap.parse_args()
    if args.last < args.first:
        ap.error(f'LAST ({args.last}) is before FIRST ({args.first})')
    measure(args.run, args.own, list(range(args.first, args.last + 1)))
    if args.picture:
        picture(args.run, args.own, args.frames or [args.first], args.picture)


if __name__ == '__main__':
    main()
