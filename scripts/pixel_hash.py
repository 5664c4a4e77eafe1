"""The hash of an image's decoded pixels, not of its file bytes (pure Python: no numpy or
OpenEXR needed). For an EXR, every channel's name, type, size and raw samples (beauty and
layers; ZIP/ZIPS/uncompressed single-part scanline files are decoded, others fall back to
the file bytes): its header (the command line, the render's timings) is left out. For a
PNG, its size, colour type and unfiltered 8-bit samples.

Usage: python3 scripts/pixel_hash.py IMAGE... [3>per-channel.txt]
Prints `<sha256>  <file>` per image; with file descriptor 3 open, each channel's hash too.
Used by scripts/image_hashes.sh and scripts/slurm-test.sh.
"""
import hashlib, itertools, os, struct, sys, zlib

def chlist(v):
    out, i = [], 0
    while v[i] != 0:
        j = v.index(0, i)
        name = v[i:j].decode()
        ptype, _plinear, xs, ys = struct.unpack_from("<iB3xii", v, j + 1)
        out.append((name, ptype, xs, ys))
        i = j + 1 + 16
    return out

UNDELTA = bytes((x - 128) & 255 for x in range(256))
MASK = (255).__and__

def unzip(data, n):
    t = zlib.decompress(data)
    assert len(t) == n, (len(t), n)
    if not t:
        return t
    t = bytes(map(MASK, itertools.accumulate(t[:1] + t[1:].translate(UNDELTA))))
    o = bytearray(n)
    half = (n + 1) // 2
    o[0::2], o[1::2] = t[:half], t[half:]
    return bytes(o)

def exr_channels(path):
    """[(name, type, w, h, bytes)] of a single-part scanline EXR (NONE, ZIPS, ZIP)."""
    b = open(path, "rb").read()
    assert b[:4] == b"\x76\x2f\x31\x01", "not an EXR"
    flags = struct.unpack_from("<I", b, 4)[0]
    # Tiled (0x200), deep (0x800) or multi-part (0x1000); long names (0x400) are fine.
    if flags & 0x1A00:
        raise ValueError("tiled, deep or multi-part EXR")
    i, attrs = 8, {}
    while b[i] != 0:
        j = b.index(0, i); name = b[i:j].decode()
        k = b.index(0, j + 1); typ = b[j + 1:k].decode()
        size = struct.unpack_from("<i", b, k + 1)[0]
        attrs[name] = (typ, b[k + 5:k + 5 + size])
        i = k + 5 + size
    i += 1
    chans = chlist(attrs["channels"][1])
    comp = attrs["compression"][1][0]
    x0, y0, x1, y1 = struct.unpack("<iiii", attrs["dataWindow"][1])
    w, h = x1 - x0 + 1, y1 - y0 + 1
    lines = {0: 1, 2: 1, 3: 16}.get(comp)
    if lines is None:
        raise ValueError(f"compression {comp} not decoded here")
    if any(xs != 1 or ys != 1 for _, _, xs, ys in chans):
        raise ValueError("subsampled channels")
    size = [2 if t == 1 else 4 for _, t, _, _ in chans]
    nchunks = (h + lines - 1) // lines
    offsets = struct.unpack_from(f"<{nchunks}Q", b, i)
    rows = [[None] * h for _ in chans]
    for off in offsets:
        y, n = struct.unpack_from("<ii", b, off)
        data = b[off + 8:off + 8 + n]
        ly = min(lines, y1 + 1 - y)
        raw = ly * w * sum(size)
        if comp != 0 and n < raw:
            data = unzip(data, raw)
        assert len(data) == raw, (path, y, len(data), raw)
        p = 0
        for r in range(ly):
            for c, s in enumerate(size):
                rows[c][y - y0 + r] = data[p:p + w * s]
                p += w * s
    out = []
    for c, (name, t, _, _) in enumerate(chans):
        assert all(r is not None for r in rows[c]), f"{path}: missing scanlines"
        out.append((name, t, w, h, b"".join(rows[c])))
    return out

def paeth(a, b, c):
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    return a if pa <= pb and pa <= pc else (b if pb <= pc else c)

def png_pixels(path):
    b = open(path, "rb").read()
    assert b[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    i, idat = 8, []
    while i < len(b):
        n, typ = struct.unpack_from(">I4s", b, i)
        body = b[i + 8:i + 8 + n]
        if typ == b"IHDR":
            w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
        elif typ == b"IDAT":
            idat.append(body)
        i += 12 + n
    raw = zlib.decompress(b"".join(idat))
    bpp = {0: 1, 2: 3, 4: 2, 6: 4}.get(ctype)
    if depth != 8 or interlace or bpp is None:
        return (w, h, depth, ctype, raw)  # still filter-dependent; fine for one encoder
    stride = w * bpp
    prev, out, p = bytearray(stride), bytearray(), 0
    for _ in range(h):
        f, line = raw[p], bytearray(raw[p + 1:p + 1 + stride])
        p += 1 + stride
        if f == 1:
            for x in range(bpp, stride):
                line[x] = (line[x] + line[x - bpp]) & 255
        elif f == 2:
            for x in range(stride):
                line[x] = (line[x] + prev[x]) & 255
        elif f == 3:
            for x in range(stride):
                a = line[x - bpp] if x >= bpp else 0
                line[x] = (line[x] + ((a + prev[x]) >> 1)) & 255
        elif f == 4:
            for x in range(stride):
                a = line[x - bpp] if x >= bpp else 0
                c = prev[x - bpp] if x >= bpp else 0
                line[x] = (line[x] + paeth(a, prev[x], c)) & 255
        out += line
        prev = line
    return (w, h, depth, ctype, bytes(out))

try:
    details = os.fdopen(3, "w")
except OSError:
    details = open(os.devnull, "w")
for f in sys.argv[1:]:
    total = hashlib.sha256()
    if f.endswith(".exr"):
        try:
            chans = exr_channels(f)
        except (ValueError, AssertionError, KeyError) as e:
            print(f"{f}: {e}: hashing the file bytes", file=sys.stderr)
            total.update(open(f, "rb").read())
            chans = []
        for name, t, w, h, data in chans:
            head = f"{name}\0{t}\0{w}\0{h}\0".encode()
            total.update(head + data)
            print(f"{hashlib.sha256(head + data).hexdigest()}  {f}:{name}", file=details)
    else:
        w, h, depth, ctype, data = png_pixels(f)
        total.update(f"png\0{w}\0{h}\0{depth}\0{ctype}\0".encode() + data)
    print(f"{total.hexdigest()}  {f}", flush=True)
