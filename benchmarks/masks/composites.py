#!/usr/bin/env python3
"""Person-mask test data with a known answer (issue 18): the UBC clip's frames (white backdrop,
so the true mask is known) pasted over natural backgrounds from Debian's opencv-doc.

  composites.py OUT [--frames 120]

OUT/truth/frameK.png       the true mask: any channel more than 24 below white (shadows on the
                           backdrop, 10-16 below white, are not the person)
OUT/<background>/frames/   the composites (a 3x3-blurred matte, as a camera's soft edge)
OUT/<background>/iuv       a link to the clip's raw DensePose IUV
Backgrounds: building, fruits, aero1 (stills the method was tuned on), home, messi5, baboon
(stills it was not), vtest (vtest.avi: a static camera with people walking), and pan (a camera
panning across building.jpg, 1 px a frame).
"""
import argparse
import os

import cv2
import numpy as np

CLIP = os.path.join(os.path.dirname(__file__), '..', '..', '..', 'shared', 'data', 'ubc-fashion-1')
SAMPLES = '/usr/share/doc/opencv-doc/examples/data/'
STILLS = ['building', 'fruits', 'aero1', 'home', 'messi5', 'baboon']
TOLERANCE = 24


def true_mask(frame):
    fg = ((255 - frame.astype(np.int16)).max(axis=2) > TOLERANCE).astype(np.uint8) * 255
    fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3)))
    for keep_border, value in ((False, 0), (True, 255)):  # specks out, then small holes filled
        target = fg if value == 0 else (fg == 0).astype(np.uint8)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(target, 8)
        for i in range(1, n):
            x, y, w, h, area = stats[i]
            border = x == 0 or y == 0 or x + w == fg.shape[1] or y + h == fg.shape[0]
            if area < 32 and not (keep_border and border):
                fg[labels == i] = value
    return fg


def square(image, size):
    h, w = image.shape[:2]
    s = min(h, w)
    image = image[(h - s) // 2:(h - s) // 2 + s, (w - s) // 2:(w - s) // 2 + s]
    return cv2.resize(image, (size, size), interpolation=cv2.INTER_AREA)


def video(name, n, gain=1.0):
    """The first n frames of an opencv-doc video, squared to 256x256, times gain."""
    frames, capture = [], cv2.VideoCapture(SAMPLES + name)
    while len(frames) < n:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(np.clip(square(frame, 256) * gain, 0, 255).astype(np.uint8))
    return frames


def arguments(frames):
    """The output folder and the number of frames (`frames` by default) from the command line."""
    ap = argparse.ArgumentParser()
    ap.add_argument('out')
    ap.add_argument('--frames', type=int, default=frames)
    return ap.parse_args()


def make_case(out, name):
    """OUT/NAME/frames/, and OUT/NAME/iuv linked to the clip's raw IUV."""
    os.makedirs(os.path.join(out, name, 'frames'), exist_ok=True)
    link = os.path.join(out, name, 'iuv')
    if not os.path.exists(link):
        os.symlink(os.path.abspath(os.path.join(CLIP, 'iuv')), link)


def soft_alpha(mask):
    """The person's mask as an alpha with a 1-pixel soft edge, H x W x 1."""
    return cv2.GaussianBlur(mask, (3, 3), 0).astype(np.float32)[..., None] / 255


def write_composite(out, name, i, person, alpha, scene):
    """Frame i of case NAME: the person over the scene through alpha, rounded to 8 bits."""
    composite = person * alpha + scene.astype(np.float32) * (1 - alpha)
    cv2.imwrite(os.path.join(out, name, 'frames', f'frame{i}.png'),
                np.clip(composite + 0.5, 0, 255).astype(np.uint8))


def main():
    args = arguments(120)
    n = args.frames
    backgrounds = {name: [square(cv2.imread(SAMPLES + name + '.jpg'), 256)] for name in STILLS}
    backgrounds['vtest'] = video('vtest.avi', n)
    # A camera panning 1 px a frame across building.jpg: no one background to learn.
    wide = square(cv2.imread(SAMPLES + 'building.jpg'), 384)
    backgrounds['pan'] = [wide[64:320, i:i + 256] for i in range(min(n, 128))]
    os.makedirs(os.path.join(args.out, 'truth'), exist_ok=True)
    for name in backgrounds:
        make_case(args.out, name)
    for i in range(n):
        frame = cv2.imread(os.path.join(CLIP, 'frames', f'frame{i}.png'))
        mask = true_mask(frame)
        cv2.imwrite(os.path.join(args.out, 'truth', f'frame{i}.png'), mask)
        alpha = soft_alpha(mask)
        for name, frames in backgrounds.items():
            write_composite(args.out, name, i, frame, alpha, frames[i % len(frames)])


if __name__ == '__main__':
    main()
