#!/usr/bin/env python3
"""The hard person-mask cases: UBC clip 1 with its dress recoloured, pasted over dark, cluttered,
moving and shaking scenes made from Debian's opencv-doc. The truth is the clip's white-backdrop
mask (composites.py's true_mask), so every case has a known answer.

  hard_cases.py OUT [--frames 60]

Dresses (the dress = the true person's pixels on the DensePose torso, upper legs and upper arms,
and those past the support but for the hair, whose nearest part is the head: the flare):
  black    the dress's shading at 15 %: a black dress with its folds
  mean     the scene's mean colour, the shading at a quarter of its contrast: no colour says person
  pattern  black and white diagonal stripes 6 px wide, shaded: edges everywhere inside the person
Scenes (256x256):
  dark     building.jpg at 30 % brightness (still)
  night    vtest.avi at 40 % (a still camera, people walking behind)
  cartoon  Megamind.avi (a moving scene and camera)
  blur     stuff.jpg blurred (sigma 3): a cluttered still out of focus
  shake    fruits.jpg, the camera shaking up to 2 px a frame
OUT/truth/frameK.png, OUT/<dress>-<scene>/frames/, OUT/<dress>-<scene>/iuv (a link to the clip's IUV).
"""
import os

import cv2
import numpy as np

from composites import CLIP, SAMPLES, arguments, make_case, soft_alpha, square, true_mask, video, write_composite

DRESS_PARTS = [1, 2, 7, 8, 9, 10, 15, 16, 17, 18]  # DensePose I: torso, upper legs, upper arms
HEAD_PARTS = [23, 24]


def shaking(image, n, seed=1):
    rng = np.random.default_rng(seed)
    wide = square(image, 264)
    shifts = rng.integers(-2, 3, size=(n, 2)) + 4
    return [wide[dy:dy + 256, dx:dx + 256] for dy, dx in shifts]


def scenes(n):
    still = lambda name: square(cv2.imread(SAMPLES + name), 256)
    return {
        'dark': [(still('building.jpg') * 0.3).astype(np.uint8)],
        'night': video('vtest.avi', n, 0.4),
        'cartoon': video('Megamind.avi', n),
        'blur': [cv2.GaussianBlur(still('stuff.jpg'), (0, 0), 3)],
        'shake': shaking(cv2.imread(SAMPLES + 'fruits.jpg'), n),
    }


def dress_of(mask, iuv):
    """The person's pixels on a dress part, or off the support and not nearest the head."""
    parts = iuv[..., 0]
    _, labels = cv2.distanceTransformWithLabels((parts == 0).astype(np.uint8), cv2.DIST_L2, 3,
                                                labelType=cv2.DIST_LABEL_PIXEL)
    part_of_label = np.zeros(labels.max() + 1, np.uint8)
    part_of_label[labels[parts > 0]] = parts[parts > 0]
    nearest = part_of_label[labels]
    on = np.isin(parts, DRESS_PARTS)
    off = (parts == 0) & ~np.isin(nearest, HEAD_PARTS)
    return (mask > 0) & (on | off)


def recolour(frame, dress, how, scene_mean):
    lum = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY).astype(np.float32)
    shade = lum / max(1.0, lum[dress].mean())
    out = frame.astype(np.float32)
    if how == 'black':
        new = np.repeat((0.15 * lum)[..., None], 3, axis=2)
    elif how == 'mean':
        new = scene_mean[None, None, :] + 0.25 * (lum - lum[dress].mean())[..., None]
    else:
        ys, xs = np.nonzero(dress)
        y0, x0 = (ys.min(), xs.min()) if len(ys) else (0, 0)  # the stripes travel with the person
        yy, xx = np.mgrid[0:frame.shape[0], 0:frame.shape[1]]
        stripes = np.where(((xx - x0 + yy - y0) // 6) % 2 == 0, 235.0, 20.0)
        new = np.repeat((stripes * np.clip(shade, 0.5, 1.2))[..., None], 3, axis=2)
    out[dress] = new[dress]
    return np.clip(out, 0, 255)


def main():
    args = arguments(60)
    n = args.frames
    backgrounds = scenes(n)
    os.makedirs(os.path.join(args.out, 'truth'), exist_ok=True)
    cases = [(d, s) for d in ('black', 'mean', 'pattern') for s in backgrounds]
    for d, s in cases:
        make_case(args.out, f'{d}-{s}')
    means = {s: np.mean([f.reshape(-1, 3).mean(axis=0) for f in frames], axis=0) for s, frames in backgrounds.items()}
    for i in range(n):
        frame = cv2.imread(os.path.join(CLIP, 'frames', f'frame{i}.png'))
        iuv = cv2.imread(os.path.join(CLIP, 'iuv', f'frame{i}_IUV.png'))
        mask = true_mask(frame)
        cv2.imwrite(os.path.join(args.out, 'truth', f'frame{i}.png'), mask)
        dress = dress_of(mask, iuv)
        alpha = soft_alpha(mask)
        for d, s in cases:
            write_composite(args.out, f'{d}-{s}', i, recolour(frame, dress, d, means[s]), alpha,
                            backgrounds[s][i % len(backgrounds[s])])


if __name__ == '__main__':
    main()
