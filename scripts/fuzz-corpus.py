#!/usr/bin/env python3
"""Writes the fuzz targets' seed corpora into fuzz/corpus/<target>/ (not committed).

Seeds come from the sample models in ../shared/assets (never copied into the repository:
the corpus folder is ignored by git) plus small files this script writes itself:

- gltf:      every .glb as is; every .gltf packed into a self-contained GLB (its buffers and
             images moved into the binary chunk, since the fuzz target refuses side files);
             and a few tiny hand-written documents (empty scene, one triangle, a node cycle).
- texture:   every image inside the sample models (PNG, JPEG) and tiny PNGs written here.
- integrate, filters: a few fixed byte strings (the targets decode any bytes).

Usage: scripts/fuzz-corpus.py [ASSETS_DIR]   (default: ../shared/assets beside the repo)
"""
import json
import os
import struct
import sys
import zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ASSETS = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT.parent / "shared" / "assets"
OUT = ROOT / "fuzz" / "corpus"


def write(target, name, data):
    folder = OUT / target
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_bytes(data)


def glb(doc, blob=b""):
    """A GLB container: JSON chunk (space padded) and, if any, a BIN chunk (zero padded)."""
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    chunks = struct.pack("<II", len(js), 0x4E4F534A) + js
    if blob:
        blob += b"\0" * (-len(blob) % 4)
        chunks += struct.pack("<II", len(blob), 0x004E4942) + blob
    return struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)) + chunks


def parse_glb(data):
    """(json document, binary chunk) of a GLB file."""
    length = struct.unpack_from("<I", data, 8)[0]
    offset, doc, blob = 12, None, b""
    while offset + 8 <= length:
        size, kind = struct.unpack_from("<II", data, offset)
        body = data[offset + 8 : offset + 8 + size]
        if kind == 0x4E4F534A:
            doc = json.loads(body)
        elif kind == 0x004E4942:
            blob = bytes(body)
        offset += 8 + size
    return doc, blob


def pack_gltf(path):
    """A .gltf with side files → one self-contained GLB."""
    doc = json.loads(path.read_text())
    folder = path.parent
    blob = bytearray()
    starts = []
    for buffer in doc.get("buffers", []):
        data = (folder / buffer["uri"]).read_bytes()
        blob += b"\0" * (-len(blob) % 4)
        starts.append(len(blob))
        blob += data
    for view in doc.get("bufferViews", []):
        view["byteOffset"] = view.get("byteOffset", 0) + starts[view["buffer"]]
        view["buffer"] = 0
    for image in doc.get("images", []):
        if "uri" in image:
            data = (folder / image.pop("uri")).read_bytes()
            blob += b"\0" * (-len(blob) % 4)
            doc.setdefault("bufferViews", []).append(
                {"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)}
            )
            blob += data
            image["bufferView"] = len(doc["bufferViews"]) - 1
            image["mimeType"] = "image/jpeg" if data[:2] == b"\xff\xd8" else "image/png"
    doc["buffers"] = [{"byteLength": len(blob)}]
    return glb(doc, bytes(blob))


def png(width, height, rgba_rows):
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    raw = b"".join(b"\0" + row for row in rgba_rows)
    header = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


def images_of(doc, blob):
    for image in doc.get("images", []):
        if "bufferView" in image:
            view = doc["bufferViews"][image["bufferView"]]
            start = view.get("byteOffset", 0)
            yield blob[start : start + view["byteLength"]]


def one_triangle(extra=None):
    positions = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)
    uvs = struct.pack("<6f", 0, 0, 1, 0, 0, 1)
    texture = png(2, 2, [bytes([255, 0, 0, 255, 0, 255, 0, 255]), bytes([0, 0, 255, 255, 255, 255, 255, 255])])
    blob = positions + uvs + texture
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"wrapS": 33648, "wrapT": 33071}],
        "images": [{"bufferView": 2, "mimeType": "image/png"}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"},
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 24},
            {"buffer": 0, "byteOffset": 60, "byteLength": len(texture)},
        ],
        "buffers": [{"byteLength": len(blob)}],
    }
    if extra:
        extra(doc)
    return glb(doc, blob)


def main():
    have_assets = ASSETS.is_dir()
    if have_assets:
        for path in sorted(ASSETS.rglob("*")):
            if path.suffix == ".glb":
                data = path.read_bytes()
                write("gltf", path.name, data)
                doc, blob = parse_glb(data)
                for i, image in enumerate(images_of(doc, blob)):
                    write("texture", f"{path.stem}-{i}", image)
            elif path.suffix == ".gltf":
                write("gltf", path.stem + ".glb", pack_gltf(path))
            elif path.suffix in (".png", ".jpg", ".jpeg"):
                write("texture", path.name, path.read_bytes())
    else:
        print(f"note: no sample models at {ASSETS}; only the written seeds", file=sys.stderr)

    write("gltf", "empty-scene.gltf", b'{"asset":{"version":"2.0"},"scenes":[{"nodes":[]}]}')
    write("gltf", "one-triangle.glb", one_triangle())

    def cycle(doc):
        doc["nodes"] = [{"mesh": 0, "children": [1]}, {"children": [0]}]

    write("gltf", "node-cycle.glb", one_triangle(cycle))

    def indexed(doc):
        doc["accessors"].append({"bufferView": 3, "componentType": 5123, "count": 3, "type": "SCALAR"})
        doc["bufferViews"].append({"buffer": 0, "byteOffset": 0, "byteLength": 6})
        doc["meshes"][0]["primitives"][0]["indices"] = 2

    write("gltf", "indexed.glb", one_triangle(indexed))

    write("texture", "2x2.png", png(2, 2, [bytes(range(8)), bytes(range(8, 16))]))
    write("texture", "1x1.png", png(1, 1, [bytes([9, 99, 199, 255])]))
    write("texture", "3x5.png", png(3, 5, [bytes((x * 37 + y * 11) % 256 for x in range(12)) for y in range(5)]))

    for target in ("integrate", "filters"):
        write(target, "zeros", bytes(64))
        write(target, "ramp", bytes(range(256)))
        write(target, "ones", b"\xff" * 128)
        write(target, "mixed", bytes((i * 97 + 13) % 256 for i in range(300)))

    for target in sorted(os.listdir(OUT)):
        print(f"{target}: {len(os.listdir(OUT / target))} seeds")


if __name__ == "__main__":
    main()
