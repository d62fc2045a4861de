#!/usr/bin/env python3
"""Big-endian PLY checked against an independent writer and reader (Python's struct, '>').

vqm's own round trips (write big endian, read it back) pass when the writer and the reader are
wrong in the same way; here the bytes are packed and decoded without vqm:
  1. a big-endian file packed here is read by `vqm transform` and written as ASCII;
  2. an ASCII file is written by vqm as big endian (--out-format ply-binary-be) and unpacked here;
  3. the big-endian file of 1 is transformed big endian to big endian and unpacked here.
Every coordinate and translation is a multiple of 1/8 well inside float range, so x + v is exact
in float and double and the expected values are compared exactly.

Usage: ply_big_endian.py VQM_BINARY SCRATCH_DIR
"""
import os
import struct
import subprocess
import sys

VERTEX_PROPS = [("float", "x"), ("float", "y"), ("float", "z"), ("short", "s"),
                ("uint", "u"), ("double", "d"), ("uchar", "red"), ("double", "w")]
CODES = {"float": "f", "double": "d", "short": "h", "uint": "I", "uchar": "B", "int": "i"}
TRANSLATE = (1.0, -2.0, 0.5)


def vertices():
    out = []
    for k in range(7):
        out.append((k * 1.125 - 3.0, 100.5 - k * 0.25, -k * 7.875, -300 + 97 * k,
                    4000000000 - 123457 * k, 1.0e300 / (k + 1), 40 * k, -k / 3.0))
    return out


FACES = [(0, 1, 2), (2, 3, 4, 5), (6, 5, 0)]


def header(encoding, n_vertices, coordinate_type="float"):
    lines = ["ply", "format %s 1.0" % encoding, "comment packed by ply_big_endian.py",
             "element vertex %d" % n_vertices]
    for t, name in VERTEX_PROPS:
        lines.append("property %s %s" % (coordinate_type if name in "xyz" else t, name))
    lines += ["element face %d" % len(FACES), "property list uchar int vertex_indices",
              "end_header"]
    return ("\n".join(lines) + "\n").encode("ascii")


def pack_big_endian(verts, coordinate_type="float"):
    fmt = ">" + "".join(CODES[coordinate_type if n in "xyz" else t] for t, n in VERTEX_PROPS)
    body = b"".join(struct.pack(fmt, *v) for v in verts)
    for f in FACES:
        body += struct.pack(">B%di" % len(f), len(f), *f)
    return header("binary_big_endian", len(verts), coordinate_type) + body


def write_ascii(verts):
    text = header("ascii", len(verts)).decode("ascii")
    for v in verts:
        text += " ".join(repr(x) for x in v) + "\n"
    for f in FACES:
        text += "%d %s\n" % (len(f), " ".join(str(i) for i in f))
    return text.encode("ascii")


def split_header(data):
    end = data.index(b"end_header\n") + len(b"end_header\n")
    return data[:end].decode("ascii").splitlines(), data[end:]


def expected(verts):
    return [(v[0] + TRANSLATE[0], v[1] + TRANSLATE[1], v[2] + TRANSLATE[2]) + tuple(v[3:])
            for v in verts]


def unpack_big_endian(data, n, coordinate_type="float"):
    lines, body = split_header(data)
    if "format binary_big_endian 1.0" not in lines:
        raise AssertionError("not big endian: %r" % lines[:3])
    fmt = ">" + "".join(CODES[coordinate_type if n_ in "xyz" else t] for t, n_ in VERTEX_PROPS)
    size = struct.calcsize(fmt)
    verts = [struct.unpack_from(fmt, body, k * size) for k in range(n)]
    at, faces = n * size, []
    for _ in FACES:
        (count,) = struct.unpack_from(">B", body, at)
        faces.append(struct.unpack_from(">%di" % count, body, at + 1))
        at += 1 + 4 * count
    if at != len(body):
        raise AssertionError("%d bytes after the faces" % (len(body) - at))
    return verts, faces


def parse_ascii(data, n):
    lines, body = split_header(data)
    rows = body.decode("ascii").split("\n")
    verts = [tuple(float(x) for x in rows[k].split()) for k in range(n)]
    faces = [tuple(int(x) for x in rows[n + k].split()[1:]) for k in range(len(FACES))]
    return verts, faces


def same(got, want, what):
    if len(got) != len(want):
        raise AssertionError("%s: %d rows, want %d" % (what, len(got), len(want)))
    for k, (g, w) in enumerate(zip(got, want)):
        if tuple(float(x) for x in g) != tuple(float(x) for x in w):
            raise AssertionError("%s row %d: got %r, want %r" % (what, k, g, w))


def vqm(binary, *args):
    cmd = [binary, "transform", *args, "--translate", "%r,%r,%r" % TRANSLATE, "--device", "cpu",
           "--quiet"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise AssertionError("%s: exit %d: %s" % (" ".join(cmd), r.returncode, r.stderr))


def main():
    binary, scratch = sys.argv[1], sys.argv[2]
    os.makedirs(scratch, exist_ok=True)
    path = lambda name: os.path.join(scratch, name)
    verts = vertices()
    want = expected(verts)
    for coordinate_type in ("float", "double"):
        be = path("in_be_%s.ply" % coordinate_type)
        with open(be, "wb") as f:
            f.write(pack_big_endian(verts, coordinate_type))
        # 1. vqm reads big endian.
        vqm(binary, be, path("out_ascii.ply"), "--out-format", "ply-ascii")
        got, faces = parse_ascii(open(path("out_ascii.ply"), "rb").read(), len(verts))
        same(got, want, "read big endian (%s x y z)" % coordinate_type)
        same(faces, FACES, "faces read big endian")
        # 3. big endian to big endian.
        vqm(binary, be, path("out_be_be.ply"))
        got, faces = unpack_big_endian(open(path("out_be_be.ply"), "rb").read(), len(verts),
                                       coordinate_type)
        same(got, want, "big endian to big endian (%s x y z)" % coordinate_type)
        same(faces, FACES, "faces big endian to big endian")
    # 2. vqm writes big endian.
    with open(path("in_ascii.ply"), "wb") as f:
        f.write(write_ascii(verts))
    vqm(binary, path("in_ascii.ply"), path("out_be.ply"), "--out-format", "ply-binary-be")
    got, faces = unpack_big_endian(open(path("out_be.ply"), "rb").read(), len(verts))
    same(got, want, "written big endian")
    same(faces, FACES, "faces written big endian")
    print("big-endian PLY: read, written and passed through match struct's packing")


if __name__ == "__main__":
    try:
        main()
    except AssertionError as e:
        print("FAIL:", e)
        sys.exit(1)
