#!/usr/bin/env python3
"""Crafts the abusive inputs of analysis/robustness.md into the current directory.

usage: python3 robustness_inputs.py CALIB.json  (a calibration from spincam calibrate,
whose kernel sits beside it; the 1 MB JSON cases are built from it)

TIFFs: little-endian classic TIFF, one image directory, hand-assembled so that a header
can claim what its data do not hold."""
import json, struct, zlib, sys
def tiff(path, w, h, bits, spp, comp, strips, rps, fmt=1, photometric=1):
    # strips: list of bytes (already compressed)
    n = len(strips)
    entries = []
    def e(tag, typ, count, value): entries.append((tag, typ, count, value))
    hdr = 8
    nent = 11
    ifd_size = 2 + 12 * nent + 4
    arrays = hdr + ifd_size
    bps_at = arrays; arrays += 2 * spp if spp > 2 else 0
    off_at = arrays; cnt_at = arrays + 4 * n
    data_at = cnt_at + 4 * n if n > 1 else arrays
    offs = []; pos = data_at
    for s in strips: offs.append(pos); pos += len(s)
    e(256, 4, 1, w); e(257, 4, 1, h)
    e(258, 3, spp, bps_at if spp > 2 else bits | (bits << 16 if spp == 2 else 0))
    e(259, 3, 1, comp); e(262, 3, 1, photometric)
    e(273, 4, n, off_at if n > 1 else offs[0]); e(277, 3, 1, spp); e(278, 4, 1, rps)
    e(279, 4, n, cnt_at if n > 1 else len(strips[0])); e(284, 3, 1, 1); e(339, 3, 1, fmt)
    assert len(entries) == nent
    b = bytearray(b'II*\0' + struct.pack('<I', 8) + struct.pack('<H', nent))
    for t, ty, c, v in entries: b += struct.pack('<HHII', t, ty, c, v)
    b += struct.pack('<I', 0)
    if spp > 2: b += struct.pack('<%dH' % spp, *([bits] * spp))
    if n > 1:
        b += struct.pack('<%dI' % n, *offs) + struct.pack('<%dI' % n, *[len(s) for s in strips])
    assert len(b) == data_at, (len(b), data_at)
    for s in strips: b += s
    open(path, 'wb').write(b)
    return len(b)


def deflated_zeros(n):
    co = zlib.compressobj(9)
    chunk = bytes(1 << 24)
    out = []
    while n > 0:
        k = min(n, len(chunk))
        out.append(co.compress(chunk[:k]))
        n -= k
    out.append(co.flush())
    return b''.join(out)

# 8100 pixels of 12000 16-bit samples in one deflated strip (213 KB; 194 MB decoded)
tiff('samples12000.tif', 90, 90, 16, 12000, 8, [deflated_zeros(90 * 90 * 12000 * 2)], 90)
# 87000 pixels of 12000 samples (2 MB; 2.1 GB decoded)
tiff('samples12000_2mb.tif', 300, 290, 16, 12000, 8, [deflated_zeros(300 * 290 * 12000 * 2)], 290)
# 16384^2 RGBA 16-bit claiming one strip of a few deflated bytes (166 bytes)
tiff('tiny_rgba.tif', 16384, 16384, 16, 4, 8, [zlib.compress(bytes(64))], 16384, photometric=2)
# the same in mono, within the default sample limit (158 bytes)
tiff('tiny_mono.tif', 16384, 16384, 16, 1, 8, [zlib.compress(bytes(64))], 16384)
# a real 16384^2 8-bit deflate image of zeros, 64 rows per strip (268 KB)
c = zlib.compress(bytes(16384 * 64), 9)
tiff('deflate16k.tif', 16384, 16384, 8, 1, 8, [c] * 256, 64)

if len(sys.argv) > 1:
    cal = json.load(open(sys.argv[1]))
    # a calibration whose notes hold one 70000-key object (1.4 MB)
    cal['notes'] = [{'key%06d' % i: i for i in range(70000)}]
    open('cal_1mb.json', 'w').write(json.dumps(cal))
    # a scene with a 50000-point table waveform (0.9 MB), one value short so that it
    # fails right after parsing
    n = 50000
    scene = {'schema': 'spincam-scene/1', 'sensor': {'width': 64, 'height': 64},
             'optics': {'psf': 'point'}, 'rotation': {'rpm': 15000, 'exposure': '1ms'},
             'sources': [{'position': [32, 32], 'photons': 1000,
                          'waveform': {'type': 'table', 't_s': [i * 1e-8 for i in range(n)],
                                       'values': [1.0] * (n - 1)}}]}
    open('scene_1mb.json', 'w').write(json.dumps(scene))
