#!/usr/bin/env python3
"""Writes the seed corpus of the fuzz harnesses (tests/fuzz/corpus/<harness>/seed-*): small files
cut from the real data (the Stanford bunny of tests/data) and small generated ones, each a few
hundred bytes so that libFuzzer mutates them quickly. Inputs that crashed a harness are kept
beside them as crash-* files (never regenerated). Run from anywhere: python3 make_corpus.py"""
import os
import struct

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(os.path.dirname(here))


def put(harness, name, data):
    d = os.path.join(here, "corpus", harness)
    os.makedirs(d, exist_ok=True)
    if isinstance(data, str):
        data = data.encode("latin-1")
    with open(os.path.join(d, "seed-" + name), "wb") as f:
        f.write(data)


# --- PLY: the bunny's first vertices and faces, in the three encodings -------------------------
with open(os.path.join(root, "tests", "data", "bun_zipper.ply"), "rb") as f:
    lines = f.read().decode().splitlines()
end = lines.index("end_header")
verts = [list(map(float, l.split())) for l in lines[end + 1:end + 1 + 12]]
faces = [[3, 0, 1, 2], [3, 2, 3, 4], [3, 5, 6, 7], [3, 9, 10, 11]]


def ply_header(enc, nv, nf, props, list_types=("uchar", "int"), comments=("zipper output",)):
    h = ["ply", "format %s 1.0" % enc] + ["comment " + c for c in comments]
    h.append("element vertex %d" % nv)
    h += ["property %s %s" % (t, n) for t, n in props]
    if nf is not None:
        h.append("element face %d" % nf)
        h.append("property list %s %s vertex_indices" % list_types)
    h.append("end_header")
    return "\n".join(h) + "\n"


bunny_props = [("float", "x"), ("float", "y"), ("float", "z"), ("float", "confidence"),
               ("float", "intensity")]
body = "".join(" ".join("%g" % x for x in v) + "\n" for v in verts)
body += "".join(" ".join(str(i) for i in f) + "\n" for f in faces)
put("fuzz_ply", "bunny-ascii.ply", ply_header("ascii", len(verts), len(faces), bunny_props) + body)
for enc, e in (("binary_little_endian", "<"), ("binary_big_endian", ">")):
    b = ply_header(enc, len(verts), len(faces), bunny_props).encode()
    for v in verts:
        b += struct.pack(e + "5f", *v)
    for f in faces:
        b += struct.pack(e + "B3i", *f)
    put("fuzz_ply", "bunny-%s.ply" % enc, b)

# Normals, colours and every scalar type, doubles, both type spellings.
nprops = [("double", "x"), ("double", "y"), ("double", "z"), ("float", "nx"), ("float", "ny"),
          ("float", "nz"), ("uchar", "red"), ("uint8", "green"), ("char", "a"), ("short", "b"),
          ("ushort", "c"), ("int32", "d"), ("uint", "e")]
rows = [(1.5, -2.25, 1e300, 0, 0, 1, 255, 0, -128, -32768, 65535, -2147483648, 4294967295),
        (float("nan"), float("inf"), -0.0, 0.6, 0.8, 0, 1, 2, 3, 4, 5, 6, 7)]
txt = ply_header("ascii", 2, None, nprops, comments=("types", "obj_info generated"))
txt += "".join(" ".join(str(x) for x in r).replace("inf", "inf") + "\n" for r in rows)
put("fuzz_ply", "types-ascii.ply", txt)
for enc, e in (("binary_little_endian", "<"), ("binary_big_endian", ">")):
    b = ply_header(enc, 2, None, nprops).encode()
    for r in rows:
        b += struct.pack(e + "3d3fBBbhHiI", *r)
    put("fuzz_ply", "types-%s.ply" % enc, b)
# A list of every count type in the vertex element, and an element after the faces.
put("fuzz_ply", "vertex-list.ply",
    "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty list ushort float w\n"
    "property float y\nproperty float z\nelement edge 1\nproperty int a\nproperty int b\n"
    "end_header\n1 2 0.5 0.25 2 3\n4 0 5 6\n0 1\n")
# Limits: a header claiming 2^33 vertices, counts past 32 bits, a truncated binary body, empty.
put("fuzz_ply", "huge-count.ply",
    "ply\nformat binary_little_endian 1.0\nelement vertex 8589934592\nproperty float x\n"
    "property float y\nproperty float z\nend_header\n" + "\0" * 24)
put("fuzz_ply", "huge-list.ply",
    "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
    "property float z\nproperty list uint float l\nend_header\n" + "\0" * 12 + "\xff\xff\xff\xff")
put("fuzz_ply", "empty.ply", "")
put("fuzz_ply", "zero-vertices.ply", ply_header("ascii", 0, 0, bunny_props[:3]))

# --- XYZ text ----------------------------------------------------------------------------------
put("fuzz_xyz", "bunny.xyz", "".join(" ".join("%g" % x for x in v[:3]) + "\n" for v in verts))
put("fuzz_xyz", "columns.xyz",
    "# x y z r g b\n1 2 3 255 0 0\n\n  -1.5e3\t2 3e-2 extra text\r\n+4 nan inf\n5 6 7")
put("fuzz_xyz", "bad.xyz", "1 2\n")
put("fuzz_xyz", "empty.xyz", "")

# --- raw: first byte = format (bit 0: f64) and the float fast path (bit 1) ----------------------
pts = [v[:3] for v in verts[:5]]
f32 = b"".join(struct.pack("<3f", *p) for p in pts)
f64 = b"".join(struct.pack("<3d", *p) for p in pts)
put("fuzz_raw", "f32", b"\x00" + f32)
put("fuzz_raw", "f32-fast", b"\x02" + f32)
put("fuzz_raw", "f64", b"\x01" + f64)
put("fuzz_raw", "f32-nan", b"\x00" + struct.pack("<3I", 0x7fa00001, 0xffc00000, 0x7f800000))
put("fuzz_raw", "f64-truncated", b"\x01" + f64[:-3])

# --- parent arrays: little-endian int16 -------------------------------------------------------
def parents(name, ps):
    put("fuzz_hierarchy", name, struct.pack("<%dh" % len(ps), *ps))


parents("tree", [-1, 0, 0, 1, 1, 2, 5, -1, 7])
parents("unordered", [3, 2, -1, 2, 0])
parents("chain", [-1] + list(range(0, 63)))
parents("cycle", [1, 2, 0, -1])
parents("self", [-1, 1])
parents("out-of-range", [-1, 7, -2])

# --- transform options: one argument per line ---------------------------------------------------
opts = {
    "chain": "--scale\n2,1,0.5\n--rotate\n0,0,1,30\n--translate\n10,0,0\n--then\n--rotate\n1,0,0,90",
    "quat-invert": "--quat=1,0,0,0\n--scale=3\n--invert",
    "matrix": "--matrix\n1\n0\n0\n1\n0\n2\n0\n2\n0\n0\n3\n3\n0\n0\n0\n1",
    "singular": "--scale\n0,1,1\n--invert",
    "twice": "--rotate\n0,0,1,30\n--quat\n1,0,0,0",
    "numbers": "1e308,-1e308,.5\n--translate\n1e308,1e308,1e308\n--then\n--translate\n1e308,0,0",
}
for k, v in opts.items():
    put("fuzz_transform_options", k, v)

# --- LAS: the first 5 records of ../shared/data/simple.las (point count patched) ----------------
shared = os.path.join(os.path.dirname(root), "shared", "data")
with open(os.path.join(shared, "simple.las"), "rb") as f:
    las = bytearray(f.read())
offset = struct.unpack_from("<I", las, 96)[0]
rl = struct.unpack_from("<H", las, 105)[0]
struct.pack_into("<I", las, 107, 5)
struct.pack_into("<5I", las, 111, 5, 0, 0, 0, 0)
put("fuzz_las", "simple-5.las", bytes(las[:offset + 5 * rl]))
put("fuzz_las", "simple-header.las", bytes(las[:offset]))

# --- PCD: the first 10 points of the v.5 bunny (ascii), and generated binary clouds ------------
with open(os.path.join(shared, "bunny.pcd")) as f:
    pcd = f.read().splitlines()
data_at = next(i for i, l in enumerate(pcd) if l.startswith("DATA"))
head = [l.replace("397", "10") for l in pcd[:data_at + 1]]
put("fuzz_pcd", "bunny-10.pcd", "\n".join(head + pcd[data_at + 1:data_at + 11]) + "\n")
pts = [v[:3] for v in verts[:4]]


def pcd_header(data, fields="x y z normal_x normal_y normal_z rgb", size="4 4 4 4 4 4 4",
               types="F F F F F F U", count="1 1 1 1 1 1 1", n=len(pts)):
    return ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS %s\nSIZE %s\nTYPE %s\n"
            "COUNT %s\nWIDTH %d\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS %d\nDATA %s\n"
            % (fields, size, types, count, n, n, data))


recs = [tuple(p) + (0.0, 0.6, 0.8, 0x00ff8040 + i) for i, p in enumerate(pts)]
put("fuzz_pcd", "normals-ascii.pcd",
    pcd_header("ascii") + "".join(" ".join(str(x) for x in r) + "\n" for r in recs))
put("fuzz_pcd", "normals-binary.pcd",
    pcd_header("binary").encode() + b"".join(struct.pack("<6fI", *r) for r in recs))
# binary_compressed: field by field, then LZF as literal runs only (control byte n-1, n <= 32).
raw = b"".join(struct.pack("<%d%s" % (len(recs), "f" if k < 6 else "I"), *[r[k] for r in recs])
               for k in range(7))
lzf = b"".join(bytes([len(raw[i:i + 32]) - 1]) + raw[i:i + 32] for i in range(0, len(raw), 32))
put("fuzz_pcd", "normals-compressed.pcd",
    pcd_header("binary_compressed").encode() + struct.pack("<II", len(lzf), len(raw)) + lzf)
put("fuzz_pcd", "counts.pcd",
    pcd_header("ascii", "x y z h", "8 8 8 2", "F F F I", "1 1 1 3", 2) + "1 2 3 -1 0 7\n4 5 6 8 9 10\n")

# --- glTF: RiggedSimple (.glb and embedded .gltf) and a small hand-written tree ------------------
for name in ("RiggedSimple.glb", "RiggedSimple.gltf"):
    with open(os.path.join(shared, name), "rb") as f:
        put("fuzz_gltf", name, f.read())
put("fuzz_gltf", "tree.gltf",
    '{"asset":{"version":"2.0"},"scenes":[{"nodes":[0]}],"scene":0,"nodes":['
    '{"children":[1,2],"translation":[1,2,3]},{"rotation":[0,0,0.7071068,0.7071068]},'
    '{"scale":[2,1,1],"children":[3]},{"matrix":[1,0,0,0,0,1,0,0,0,0,1,0,5,6,7,1]}]}')
