#!/usr/bin/python3
# The Yukon sky layer against libMini's: the radiance the layer adds (image with it minus image without
# it), nebel's in linear radiance (its PNGs with tonemap none, sRGB decoded) against libMini's in 8-bit
# framebuffer units, inside the layer's footprint (pixels where either adds more than 1.5/255) and
# where neither image saturates. Debian's python3-numpy and python3-pil.
#
#   build/nebel render scenes/yukon.json -o sky.png
#   build/nebel render scenes/yukon.json --set fog.layers=[] -o nosky.png
#   tools/yukon_sky_compare.py sky.png nosky.png [../shared/data/yukon/reference]
import sys

import numpy as np
from PIL import Image


def load(p):
    return np.asarray(Image.open(p).convert('RGB')).astype(np.float64)


def linear(v):  # sRGB 8-bit -> linear
    c = v / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


ref = sys.argv[3] if len(sys.argv) > 3 else '../shared/data/yukon/reference'
nsky, nno = load(sys.argv[1]), load(sys.argv[2])
lsky, lno = load(ref + '/yukon_fog_sky_t0.png'), load(ref + '/yukon_fog_nosky_t0.png')
dn = linear(nsky) - linear(nno)  # nebel: linear radiance added by the layer
dl = (lsky - lno) / 255.0        # libMini: framebuffer units added
fn, fl = dn.max(axis=2) > 1.5 / 255, dl.max(axis=2) > 1.5 / 255
print('footprint: nebel %d px, libMini %d px, intersection over union %.4f'
      % (fn.sum(), fl.sum(), (fn & fl).sum() / (fn | fl).sum()))
rn, rl = np.where(fn.any(axis=1))[0], np.where(fl.any(axis=1))[0]
print('footprint rows: nebel %d..%d, libMini %d..%d' % (rn.min(), rn.max(), rl.min(), rl.max()))
sat = (nsky.max(axis=2) >= 255) | (lsky.max(axis=2) >= 255)
m = (fn | fl) & ~sat
print('saturated in the footprint: nebel %d px, libMini %d px; compared: %d px'
      % (((fn | fl) & (nsky.max(axis=2) >= 255)).sum(), ((fn | fl) & (lsky.max(axis=2) >= 255)).sum(), m.sum()))
print('mean added (R, G, B): nebel', np.round(dn[m].mean(axis=0), 4), 'libMini', np.round(dl[m].mean(axis=0), 4))
print('nebel / libMini:', np.round(dn[m].mean(axis=0) / dl[m].mean(axis=0), 4))
bg = (lno.max(axis=2) == 0) & (nno.max(axis=2) == 0)
for name, sel in (('over the black background', m & bg), ('over the terrain', m & ~bg)):
    print('  %s (%d px):' % (name, sel.sum()), np.round(dn[sel].mean(axis=0) / dl[sel].mean(axis=0), 4))
print('mean added 8-bit values: nebel', np.round((nsky - nno)[m].mean(axis=0), 1),
      'libMini', np.round((lsky - lno)[m].mean(axis=0), 1))
