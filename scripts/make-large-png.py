#!/usr/bin/env python3
# Writes a structured SIDE x SIDE RGBA8 PNG (gradients, a per-row shift, 3 bits of noise per
# colour channel, alpha from 192 to 255) and a one-quad glTF that uses it as base colour:
# the large texture of docs/benchmarks.md, *Memory* (peak resident memory of a load).
# Nothing but the standard library; 16384 takes about a minute and writes 800 MB.
#
#   python3 scripts/make-large-png.py OUT_DIR [SIDE]    # OUT_DIR/bigSIDE.png, bigSIDE.gltf
import random, struct, sys, zlib, json, base64, os
out = sys.argv[1] if len(sys.argv) > 1 else "."
os.makedirs(out, exist_ok=True)
S = int(sys.argv[2]) if len(sys.argv) > 2 else 16384
rnd = random.Random(7)
grad = bytearray(4 * S)
for x in range(S):
    grad[4*x] = (x * 256 // S) & 255
    grad[4*x+1] = (x * 7 // 3) & 255
    grad[4*x+2] = (255 - x * 256 // S) & 255
    grad[4*x+3] = 192 + (x * 64 // S)
grad = bytes(grad)
low = bytes(v & 7 for v in range(256))
noise = rnd.randbytes(1 << 22).translate(low)
# zero the noise on alpha bytes
nb = bytearray(noise); nb[3::4] = bytes(len(nb[3::4])); noise = bytes(nb)
def png_chunk(t, d):
    return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xffffffff)
path = os.path.join(out, f"big{S}.png")
with open(path, "wb") as f:
    f.write(b"\x89PNG\r\n\x1a\n")
    f.write(png_chunk(b"IHDR", struct.pack(">IIBBBBB", S, S, 8, 6, 0, 0, 0)))
    comp = zlib.compressobj(6)
    buf = []
    n = 4 * S
    for y in range(S):
        shift = (y * 3) & 255
        table = bytes(((v + shift) & 255) for v in range(256))
        row = grad.translate(table)
        off = (y * 7919 * 4) % ((1 << 22) - n)
        r = int.from_bytes(row, "big") ^ int.from_bytes(noise[off:off + n], "big")
        data = comp.compress(b"\x00" + r.to_bytes(n, "big"))
        if data:
            f.write(png_chunk(b"IDAT", data))
    f.write(png_chunk(b"IDAT", comp.flush()))
    f.write(png_chunk(b"IEND", b""))
# A unit quad facing +z with uv 0..1, the PNG as its base colour.
pos = [-1,-1,0, 1,-1,0, 1,1,0, -1,1,0]
uv = [0,1, 1,1, 1,0, 0,0]
idx = [0,1,2, 0,2,3]
bin_ = struct.pack("<12f", *pos) + struct.pack("<8f", *uv) + struct.pack("<6H", *idx) + b"\0\0"
g = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
     "nodes": [{"mesh": 0}],
     "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0}]}],
     "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
     "textures": [{"source": 0}], "images": [{"uri": os.path.basename(path)}],
     "buffers": [{"byteLength": len(bin_), "uri": "data:application/octet-stream;base64," + base64.b64encode(bin_).decode()}],
     "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 32}, {"buffer": 0, "byteOffset": 80, "byteLength": 12}],
     "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1,-1,0], "max": [1,1,0]},
                   {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
                   {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}]}
json.dump(g, open(os.path.join(out, f"big{S}.gltf"), "w"))
print(path, os.path.getsize(path))
