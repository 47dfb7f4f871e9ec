"""Write the hostile-input corpus: ``cases/`` (one fault per file or folder) and ``manifest.json``.

    python tests/hostile/make_corpus.py [--out DIR]   # manifest.json, and the case files (default cases/)
    python tests/hostile/make_corpus.py --check       # exit 1 if manifest.json is not up to date

Only the script and ``manifest.json`` are kept in git; the tests write the files (a few
MB, some made of hundreds of MiB of compressed zeros) into a temporary folder.

Each manifest entry: ``name``, ``fault`` (what is wrong), ``argv`` (an entry point --
``teemesh``, ``tee-check`` or ``tee-conformance`` -- and its arguments; ``{case}`` is the
case's file or folder, ``{tmp}`` a fresh folder, ``{examples}`` the examples folder),
``rc`` (the expected exit status), ``code`` (a string the output must contain: an error
code, a violation kind, or a word of the message), optional ``setup`` (things made in
``{tmp}`` first: ``fifo NAME``, ``symlink NAME TARGET``, ``sparse NAME BYTES``, ``dir
NAME``, ``file NAME`` (holding ``keep``), ``copy NAME`` (the case file)), and optional
``unchanged`` (``{tmp}`` names that must be as the setup left them). Same script, same
bytes: every file is made from fixed data.
"""

from __future__ import annotations

import io
import json
import shutil
import struct
import sys
import zipfile
import zlib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CASES = HERE / "cases"
MANIFEST = HERE / "manifest.json"
ROOT = HERE.parents[1]
EXAMPLES = ROOT / "examples"

CUBE_V = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
CUBE_F = "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n"
CUBE_OBJ = CUBE_V + CUBE_F
OFF_CUBE = ("OFF\n8 6 0\n" + CUBE_V.replace("v ", "")
            + "".join("4 " + " ".join(str(int(i) - 1) for i in ln.split()[1:]) + "\n" for ln in CUBE_F.splitlines()))


def ply(vertex_props="property float x\nproperty float y\nproperty float z\n", body=None, header_extra="",
        face_prop="property list uchar int vertex_indices\n", nv=8, nf=6, fmt="format ascii 1.0\n"):
    """An ASCII PLY cube, or the pieces given."""
    if body is None:
        body = CUBE_V.replace("v ", "") + OFF_CUBE.split("\n", 10)[10]
    return ("ply\n" + fmt + header_extra + f"element vertex {nv}\n" + vertex_props + f"element face {nf}\n"
            + face_prop + "end_header\n" + body)


class Corpus:
    def __init__(self):
        self.files: dict[str, bytes] = {}
        self.cases: list[dict] = []

    def add(self, name: str, fault: str, argv: list[str], rc: int, code: str, *, data=None, suffix="",
            folder: dict | None = None, setup=None, unchanged=None):
        """A case; ``data`` is its one file (``cases/NAME+suffix``), ``folder`` its files (``cases/NAME/``)."""
        assert all(c["name"] != name for c in self.cases), name
        if data is not None:
            self.files[name + suffix] = data.encode() if isinstance(data, str) else data
        for rel, content in (folder or {}).items():
            self.files[f"{name}/{rel}"] = content.encode() if isinstance(content, str) else content
        case = {"name": name, "fault": fault, "argv": argv, "rc": rc, "code": code}
        if data is not None or folder:
            case["path"] = name + suffix
        if setup:
            case["setup"] = setup
        if unchanged:
            case["unchanged"] = unchanged
        self.cases.append(case)


# ----------------------------------------------------------------------------- meshes

def meshes(c: Corpus):
    bad_obj = {
        "obj-empty": ("an empty file", ""),
        "obj-whitespace": ("only whitespace", " \n\t\n"),
        "obj-binary": ("binary bytes with NULs", bytes(range(256)) * 4),
        "obj-bad-utf8": ("invalid UTF-8", b"v 0 0 0\n\xff\xfe\n"),
        "obj-nul": ("a NUL byte in the text", "v 0 0 0\x00\n"),
        "obj-unknown-statement": ("an unknown statement", "v 0 0 0\nbogus 1 2\n"),
        "obj-two-coords": ("a vertex with two coordinates", "v 0 0\n"),
        "obj-nan": ("a NaN coordinate", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        "obj-inf": ("an infinite coordinate", "v inf 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        "obj-overflow": ("a coordinate that overflows to infinity", "v 1e400 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        "obj-not-a-number": ("a coordinate that is not a number", "v 0 zero 0\n"),
        "obj-long-float": ("a 5000-digit coordinate", "v 1" + "0" * 5000 + " 0 0\n"),
        "obj-index-zero": ("face index 0", CUBE_V + "f 0 1 2 3\n"),
        "obj-index-range": ("face index past the vertices", CUBE_V + "f 1 2 3 99\n"),
        "obj-relative-range": ("relative index before the first vertex", CUBE_V + "f -1 -2 -3 -99\n"),
        "obj-huge-index": ("a 30-digit face index", CUBE_V + "f 1 2 3 " + "9" * 30 + "\n"),
        "obj-long-index": ("a 5000-digit face index", CUBE_V + "f 1 2 3 " + "9" * 5000 + "\n"),
        "obj-two-corners": ("a face with two corners", CUBE_V + "f 1 2\n"),
        "obj-bad-corner": ("a face corner 1/2/3/4", CUBE_V + "f 1/2/3/4 2 3 4\n"),
        "obj-no-vertices": ("faces but no vertices", "f 1 2 3 4\n"),
        "obj-comments-only": ("only comments", "# nothing\n# here\n"),
        "obj-continuation-eof": ("a line continuation at the end", "v 0 0 \\"),
        "obj-100k-corners": ("one face with 100,000 corners", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf "
                             + " ".join(["1", "2", "3"] * 33_334) + "\n"),
        "obj-2000-corners": ("one face with 2,000 corners", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf "
                             + " ".join(["1", "2", "3"] * 667) + "\n"),
        "obj-cr-only-bad": ("CR line ends and a bad line", "v 0 0 0\rv 1 0\r"),
        "obj-bom-junk": ("a BOM then junk", "\ufeffjunk\n"),
    }
    for name, (fault, data) in bad_obj.items():
        c.add(name, fault, ["teemesh", "info", "{case}"], 2, "TM-IO", data=data, suffix=".obj")
    not_feq = {
        "obj-open-quad": ("one open quad", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", "open_boundary"),
        "obj-triangles": ("a tetrahedron (triangles)", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
                          "f 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n", "not_quad"),
        "obj-degenerate": ("a face repeating a vertex", CUBE_V + "f 1 1 2 3\n" + CUBE_F.split("\n", 1)[1],
                           "degenerate_face"),
        "obj-isolated-vertex": ("an isolated vertex", CUBE_OBJ + "v 5 5 5\n", "isolated_vertex"),
        "obj-flipped-face": ("one face with the wrong orientation", CUBE_V + "f 1 2 3 4\n"
                             + CUBE_F.split("\n", 1)[1], "inconsistent_orientation"),
        "obj-two-cubes": ("two disjoint cubes", CUBE_OBJ + CUBE_V.replace("v 0", "v 5").replace("v 1", "v 6")
                          + "".join("f " + " ".join(str(int(i) + 8) for i in ln.split()[1:]) + "\n"
                                    for ln in CUBE_F.splitlines()), "disconnected"),
        "obj-non-manifold-edge": ("an edge on three faces", CUBE_OBJ + "v 2 0 0\nv 2 0 1\nf 2 9 10 6\n",
                                  "non_manifold_edge"),
    }
    for name, (fault, data, kind) in not_feq.items():
        c.add(name, fault, ["teemesh", "info", "{case}"], 1, kind, data=data, suffix=".obj")

    bad_off = {
        "off-no-header": ("no OFF header", "8 6 0\n0 0 0\n"),
        "off-wrong-keyword": ("a wrong header keyword", "FOO\n8 6 0\n"),
        "off-binary": ("binary OFF", "OFF BINARY\n"),
        "off-4d": ("a 4-D OFF variant", "4OFF\n1 0 0\n0 0 0 0\n"),
        "off-no-counts": ("no counts line", "OFF\n"),
        "off-negative-counts": ("negative counts", "OFF\n-8 6 0\n"),
        "off-huge-counts": ("counts of 10^15 in a tiny file", "OFF\n1000000000000000 1000000000000000 0\n0 0 0\n"),
        "off-30-digit-count": ("a 30-digit count", "OFF\n" + "9" * 30 + " 6 0\n"),
        "off-extra-data": ("data after the last face", OFF_CUBE + "1 2 3\n"),
        "off-two-coords": ("a vertex with two coordinates", OFF_CUBE.replace("0 0 0\n", "0 0\n", 1)),
        "off-face-k2": ("a face of two corners", OFF_CUBE.replace("4 0 3 2 1", "2 0 3 2 1")),
        "off-face-short": ("a face listing fewer corners than declared", OFF_CUBE.replace("4 0 3 2 1", "5 0 3 2 1")),
        "off-index-range": ("a face index past the vertices", OFF_CUBE.replace("4 0 3 2 1", "4 0 3 2 99")),
        "off-nan": ("a NaN coordinate", OFF_CUBE.replace("0 0 0\n", "nan 0 0\n", 1)),
        "off-5000-corners": ("one face with 5,000 corners", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n5000 "
                             + " ".join(["0", "1", "2"] * 1667)[:-2] + "\n"),
        "off-float-count": ("a face count written 1e3", "OFF\n1e3 6 0\n"),
        "off-truncated": ("fewer data lines than declared", "\n".join(OFF_CUBE.splitlines()[:6]) + "\n"),
    }
    for name, (fault, data) in bad_off.items():
        c.add(name, fault, ["teemesh", "info", "{case}"], 2, "TM-IO", data=data, suffix=".off")

    xyz = "property float x\nproperty float y\nproperty float z\n"
    cube_body = ply().split("end_header\n")[1]
    bad_ply = {
        "ply-no-magic": ("no 'ply' line", "format ascii 1.0\n"),
        "ply-binary": ("binary PLY", ply(fmt="format binary_little_endian 1.0\n")),
        "ply-unknown-format": ("an unknown format", ply(fmt="format utf16 1.0\n")),
        "ply-version": ("version 2.0", ply(fmt="format ascii 2.0\n")),
        "ply-no-end-header": ("no end_header", "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz),
        "ply-element-before-format": ("an element before the format", "ply\nelement vertex 1\nformat ascii 1.0\n"),
        "ply-bad-count": ("an element count that is not a number",
                          ply().replace("element vertex 8", "element vertex x")),
        "ply-negative-count": ("a negative element count", ply().replace("element vertex 8", "element vertex -8")),
        "ply-duplicate-element": ("a duplicate element", ply(header_extra="element vertex 0\n")),
        "ply-property-first": ("a property before any element", "ply\nformat ascii 1.0\nproperty float x\n"),
        "ply-unknown-type": ("an unknown property type", ply(vertex_props=xyz.replace("float x", "quad x"))),
        "ply-float-count-type": ("a list count of type float",
                                 ply(face_prop="property list float int vertex_indices\n")),
        "ply-float-items": ("vertex_indices of type float",
                            ply(face_prop="property list uchar float vertex_indices\n")),
        "ply-no-x": ("no x property", ply(vertex_props=xyz.replace("property float x\n", "property float w\n"))),
        "ply-x-list": ("x as a list", ply(vertex_props=xyz.replace("float x", "list uchar float x"))),
        "ply-no-indices": ("a face element without vertex_indices", ply(face_prop="property int n\n")),
        "ply-indices-scalar": ("vertex_indices a scalar", ply(face_prop="property int vertex_indices\n")),
        "ply-no-vertex": ("no vertex element", "ply\nformat ascii 1.0\nelement face 0\n"
                          "property list uchar int vertex_indices\nend_header\n"),
        "ply-zero-vertices": ("zero vertices", ply(nv=0, nf=0, body="")),
        "ply-truncated": ("fewer lines than declared", ply(nv=9)),
        "ply-extra-data": ("data after the last element", ply() + "1 2 3\n"),
        "ply-list-short": ("a list with fewer items than declared", ply().replace("4 0 3 2 1", "5 0 3 2 1")),
        "ply-negative-list": ("a negative list length", ply().replace("4 0 3 2 1", "-4 0 3 2 1")),
        "ply-extra-values": ("extra values on a line", ply().replace("4 0 3 2 1", "4 0 3 2 1 7")),
        "ply-uchar-300": ("an uchar coordinate of 300", ply(vertex_props=xyz.replace("float", "uchar"),
                                                          body=cube_body.replace("1 0 0", "300 0 0", 1))),
        "ply-float-1e39": ("a float coordinate beyond float32", ply(body=cube_body.replace("1 0 0", "1e39 0 0", 1))),
        "ply-int-fraction": ("an int coordinate of 1.5", ply(vertex_props=xyz.replace("float", "int"),
                                                         body=cube_body.replace("1 0 0", "1.5 0 0", 1))),
        "ply-index-range": ("a face index past the vertices", ply().replace("4 0 3 2 1", "4 0 3 2 99")),
        "ply-count-type-overflow": ("300 corners in a list with an uchar count", ply(
            nv=3, nf=1, body="0 0 0\n1 0 0\n0 1 0\n300 " + " ".join(["0", "1", "2"] * 100) + "\n")),
        "ply-item-type-overflow": ("a vertex index of 256 with uchar items", ply(
            nv=257, nf=1, face_prop="property list uchar uchar vertex_indices\n",
            body="0 0 0\n" * 256 + "1 1 1\n" + "4 0 1 2 256\n")),
        "ply-unknown-keyword": ("an unknown header keyword", ply(header_extra="texture x\n")),
    }
    for name, (fault, data) in bad_ply.items():
        c.add(name, fault, ["teemesh", "info", "{case}"], 2, "TM-IO", data=data, suffix=".ply")
    c.add("ply-50k-elements", "50,000 empty elements in the header (was quadratic)", ["teemesh", "info", "{case}"],
          0, "FEQ: yes", data=ply(header_extra="".join(f"element e{i} 0\n" for i in range(50_000))), suffix=".ply")
    c.add("mesh-stl", "an unsupported extension", ["teemesh", "info", "{case}"], 2, "TM-IO", data=CUBE_OBJ,
          suffix=".stl")
    c.add("mesh-no-extension", "no extension", ["teemesh", "info", "{case}"], 2, "TM-IO", data=CUBE_OBJ)
    c.add("mesh-directory", "a folder named like a mesh", ["teemesh", "info", "{tmp}/m.obj"], 2, "TM-IO",
          setup=["dir m.obj"])
    c.add("mesh-fifo", "a FIFO as the mesh (used to hang)", ["teemesh", "info", "{tmp}/m.obj"], 2, "TM-IO",
          setup=["fifo m.obj"])
    c.add("mesh-dev-zero", "a link to /dev/zero as the mesh", ["teemesh", "info", "{tmp}/m.obj"], 2, "TM-IO",
          setup=["symlink m.obj /dev/zero"])
    c.add("mesh-dev-urandom-ply", "a link to /dev/urandom as a PLY", ["teemesh", "render", "{tmp}/m.ply", "-o",
          "{tmp}/o.png"], 2, "TM-IO", setup=["symlink m.ply /dev/urandom"])
    c.add("mesh-over-cap", "a 300 MiB mesh (sparse), over the 256 MiB cap", ["teemesh", "info", "{tmp}/m.obj"], 2,
          "larger than the limit", setup=["sparse m.obj 314572800"])
    for cmd in ("render", "decompose"):
        out = "o.png" if cmd == "render" else "o.tee"
        c.add(f"{cmd}-100k-corners", f"{cmd} of one face with 100,000 corners (render used to hang)",
              ["teemesh", cmd, "{case}", "-o", "{tmp}/" + out], 2, "TM-IO",
              data="v 0 0 0\nv 1 0 0\nv 0 1 0\nf " + " ".join(["1", "2", "3"] * 33_334) + "\n", suffix=".obj")
    big = "".join(f"v {x * 1e300!r} {y * 1e300!r} {z * 1e300!r}\n" for x, y, z in
                  (map(float, ln.split()[1:]) for ln in CUBE_V.splitlines())) + CUBE_F
    tiny = big.replace("e+300", "e-300")
    c.add("scale-1e300-decompose", "a cube at 1e300 decomposed", ["teemesh", "decompose", "{case}", "-o",
          "{tmp}/o.tee"], 1, "TM-SCALE", data=big, suffix=".obj")
    c.add("scale-1e-300-roundtrip", "a cube at 1e-300 round-tripped", ["teemesh", "roundtrip", "{case}"], 1,
          "TM-SCALE", data=tiny, suffix=".obj")
    c.add("scale-1e300-render", "a cube at 1e300 rendered (was a blank picture)", ["teemesh", "render", "{case}",
          "-o", "{tmp}/o.png"], 0, "480x480", data=big, suffix=".obj")
    c.add("scale-1e-300-seed", "a seed mesh at 1e-300", ["teemesh", "build", "{examples}/arm.tee", "--codebook",
          "{examples}/boxes.codebook.json", "--seed", "{case}", "-o", "{tmp}/o.obj"], 2, "TM-SCALE", data=tiny,
          suffix=".obj")


# ----------------------------------------------------------------------------- codebooks

def _records():
    return json.loads((EXAMPLES / "boxes.codebook.json").read_text())


def _npy(arr) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asarray(arr), allow_pickle=False)
    return buf.getvalue()


def _zip(entries: dict[str, bytes]) -> bytes:
    """A deterministic deflated zip of ``name -> bytes``."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, data in entries.items():
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, data)
    return buf.getvalue()


def _deflate(data: bytes) -> tuple[bytes, int, int]:
    """``(raw deflate stream, crc32, size)`` of ``data``."""
    comp = zlib.compressobj(9, zlib.DEFLATED, -15)
    return comp.compress(data) + comp.flush(), zlib.crc32(data), len(data)


def _zeros(size: int) -> tuple[bytes, int, int]:
    """:func:`_deflate` of ``size`` zero bytes, without holding them in memory."""
    comp, chunk, parts, crc, left = zlib.compressobj(9, zlib.DEFLATED, -15), bytes(1 << 20), [], 0, size
    while left:
        piece = chunk[:min(left, len(chunk))]
        parts.append(comp.compress(piece))
        crc = zlib.crc32(piece, crc)
        left -= len(piece)
    parts.append(comp.flush())
    return b"".join(parts), crc, size


def _zip_raw(items: list) -> bytes:
    """A zip of ``(name, (deflated, crc, size))`` items, headers written by hand (fixed 1980 date)."""
    local, central = bytearray(), bytearray()
    for name, (data, crc, size) in items:
        fname = name.encode()
        central += struct.pack("<4sHHHHHHIIIHHHHHII", b"PK\x01\x02", 20, 20, 0, 8, 0, 0x21, crc, len(data), size,
                               len(fname), 0, 0, 0, 0, 0, len(local)) + fname
        local += struct.pack("<4sHHHHHIIIHH", b"PK\x03\x04", 20, 0, 8, 0, 0x21, crc, len(data), size, len(fname),
                             0) + fname + data
    end = struct.pack("<4sHHHHIIH", b"PK\x05\x06", 0, 0, len(items), len(items), len(central), len(local), 0)
    return bytes(local + central + end)


def _npz_members(zip_bytes: bytes) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(zip_bytes)) as zf:
        return {n: zf.read(n) for n in zf.namelist()}


def codebooks(c: Corpus):
    sys.path.insert(0, str(ROOT / "reference"))
    from teemesh.geometry.records import records_from_json, save_records

    doc = _records()
    rec0 = doc["records"][0]
    check = ["tee-check", "{examples}/arm.tee", "--codebook"]
    bad_json = {
        "cbjson-empty": ("an empty file", ""),
        "cbjson-not-json": ("not JSON", "{format: teemesh"),
        "cbjson-deep-lists": ("lists nested 100,000 deep", "[" * 100_000 + "]" * 100_000),
        "cbjson-deep-dicts": ("objects nested 100,000 deep", '{"a":' * 100_000 + "1" + "}" * 100_000),
        "cbjson-2pow70": ("an index of 2**70",
                          json.dumps({**doc, "records": [{**rec0, "triangles": [[2**70, 0, 1]]}]})),
        "cbjson-bigint-scale": ("a scale of 10**400", json.dumps({**doc, "records": [{**rec0, "scale": 10**400}]})),
        "cbjson-5000-digits": ("a 5000-digit integer", '{"format": "teemesh.extrusion-record/1", "records": [{"scale": '
                               + "9" * 5000 + "}]}"),
        "cbjson-wrong-format": ("a wrong format string", json.dumps({**doc, "format": "nope"})),
        "cbjson-records-dict": ("records not a list", json.dumps({**doc, "records": {"a": 1}})),
        "cbjson-missing-key": ("a record without uv", json.dumps({**doc, "records": [
            {k: v for k, v in rec0.items() if k != "uv"}]})),
        "cbjson-uv-shape": ("uv of the wrong shape", json.dumps({**doc, "records": [{**rec0, "uv": [[1, 2, 3]]}]})),
        "cbjson-tri-range": ("triangles past the domain", json.dumps({**doc, "records": [
            {**rec0, "triangles": [[0, 1, 999]] * len(rec0["triangles"])}]})),
        "cbjson-nan-scale": ("a NaN scale", json.dumps({**doc, "records": [{**rec0, "scale": float("nan")}]})),
        "cbjson-inf-uv": ("an infinite uv", json.dumps({**doc, "records": [
            {**rec0, "uv": [[float("inf"), 0]] + rec0["uv"][1:]}]})),
        "cbjson-negative-scale": ("a negative scale", json.dumps({**doc, "records": [{**rec0, "scale": -1.0}]})),
        "cbjson-scale-1e300": ("a scale of 1e300", json.dumps({**doc, "records": [{**rec0, "scale": 1e300}]})),
        "cbjson-frames": ("frames that are not orthonormal", json.dumps({**doc, "records": [
            {**rec0, "frames": [[[2, 0, 0], [0, 1, 0], [0, 0, 1]]] * len(rec0["frames"])}]})),
        "cbjson-angles": ("angles that do not increase", json.dumps({**doc, "records": [
            {**rec0, "angles": rec0["angles"][::-1]}]})),
        "cbjson-no-records": ("no records", json.dumps({**doc, "records": []})),
        "cbjson-bad-utf8": ("invalid UTF-8", b'{"format": "\xff"}'),
        "cbjson-top-list": ("a list at the top", "[1, 2, 3]"),
        "cbjson-string": ("a string at the top", '"teemesh"'),
        "cbjson-float-tri": ("float triangle indices", json.dumps({**doc, "records": [
            {**rec0, "triangles": [[0.5, 1, 2]] + rec0["triangles"][1:]}]})),
        "cbjson-complex-ish": ("uv entries that are objects", json.dumps({**doc, "records": [
            {**rec0, "uv": [{"re": 1, "im": 0}] * len(rec0["uv"])}]})),
    }
    for name, (fault, data) in bad_json.items():
        c.add(name, fault, [*check, "{case}"], 2, "TEE-E093", data=data, suffix=".json")

    records = records_from_json((EXAMPLES / "boxes.codebook.json").read_text())
    tmp = HERE / ".tmp-cb.npz"
    save_records(tmp, records)
    good = tmp.read_bytes()
    tmp.unlink()
    members = _npz_members(good)
    head = json.loads(str(np.lib.format.read_array(io.BytesIO(members["format.npy"]))))

    def with_(**changes):
        m = dict(members)
        for k, v in changes.items():
            if v is None:
                m.pop(k + ".npy")
            else:
                m[k + ".npy"] = v if isinstance(v, bytes) else _npy(v)
        return _zip(m)

    def head_(**kw):
        return _npy(np.array(json.dumps({k: v for k, v in {**head, **kw}.items() if v is not None}, sort_keys=True)))

    uv = np.lib.format.read_array(io.BytesIO(members["uv.npy"]))
    tri = np.lib.format.read_array(io.BytesIO(members["triangles.npy"]))
    off = np.lib.format.read_array(io.BytesIO(members["uv_offsets.npy"]))
    lying = io.BytesIO()
    np.lib.format.write_array_header_1_0(lying, {"descr": "<f8", "fortran_order": False, "shape": (10**12, 2)})
    bad_npz = {
        "npz-pk-junk": ("starts with PK but is no zip", b"PK\x03\x04" + bytes(60)),
        "npz-truncated": ("a zip cut in half", good[: len(good) // 2]),
        "npz-no-checksum": ("a header without its checksum (was skipped)", with_(format=head_(checksum=None))),
        "npz-bad-checksum": ("a checksum that does not match", with_(format=head_(checksum="sha256:" + "0" * 64))),
        "npz-no-scale": ("no scale entry", with_(scale=None)),
        "npz-lying-header": ("an .npy header declaring 10^12 rows", with_(uv=lying.getvalue() + bytes(16))),
        "npz-complex": ("complex uv (was accepted with a warning)", with_(uv=uv.astype(complex))),
        "npz-object": ("an object array (a pickle)", with_(uv=b"\x93NUMPY\x01\x00v\x00{'descr': '|O', "
                                                          b"'fortran_order': False, 'shape': (1,), }" + b" " * 54
                                                          + b"\n" + bytes(8))),
        "npz-structured": ("a structured dtype", with_(uv=np.zeros(len(uv), dtype=[("a", "<f8"), ("b", "<f8")]))),
        "npz-offsets-decreasing": ("offsets that decrease", with_(uv_offsets=off[::-1].copy())),
        "npz-offsets-negative": ("negative offsets", with_(uv_offsets=off - 5)),
        "npz-count-large": ("a count past the scales", with_(format=head_(count=10**6))),
        "npz-count-negative": ("a negative count", with_(format=head_(count=-1))),
        "npz-format-not-json": ("a format entry that is not JSON", with_(format=np.array("{nope"))),
        "npz-format-other": ("a format entry of another format", with_(format=head_(format="other/1"))),
        "npz-format-deep": ("a format entry nested 100,000 deep",
                            with_(format=np.array("[" * 100_000 + "]" * 100_000))),
        "npz-uint64-tri": ("uint64 triangles past int64", with_(triangles=(tri.astype(np.uint64) + 2**63)))
        if tri.size else None,
        "npz-npy-version": ("an .npy of version 9", with_(uv=b"\x93NUMPY\x09\x00" + _npy(uv)[8:])),
        "npz-nan": ("a NaN displacement", with_(displacement=np.full_like(
            np.lib.format.read_array(io.BytesIO(members["displacement.npy"])), np.nan))),
        "npz-uv-as-int": ("uv stored as text", with_(uv=np.array(["a"] * len(uv)))),
        "npz-big-known-entry": ("a 300 MiB uv entry in a small file (over the entry cap)", _zip_raw(
            [(n, _deflate(d)) for n, d in members.items() if n != "uv.npy"] + [("uv.npy", _zeros(300 << 20))])),
    }
    for name, item in bad_npz.items():
        if item is None:
            continue
        fault, data = item
        c.add(name, fault, [*check, "{case}"], 2, "TEE-E093", data=data, suffix=".npz")
    c.add("npz-big-unknown-entry", "an unknown 200 MiB entry (was decompressed before validation)", [*check, "{case}"],
          0, "valid", data=_zip_raw([(n, _deflate(d)) for n, d in members.items()]
                                    + [("junk.npy", _zeros(200 << 20))]), suffix=".npz")
    for name, fault, setup in (("codebook-fifo", "a FIFO codebook (used to hang)", "fifo cb.npz"),
                               ("codebook-dev-zero", "/dev/zero as the codebook (read until memory ran out)",
                                "symlink cb.json /dev/zero"),
                               ("codebook-over-cap", "a 300 MiB codebook (sparse)", "sparse cb.json 314572800")):
        target = "{tmp}/" + setup.split()[1]
        c.add(name, fault, [*check, target], 2, "TEE-E093", setup=[setup])
        c.add(name + "-build", fault + ", with teemesh build",
              ["teemesh", "build", "{examples}/arm.tee", "--codebook", target, "-o", "{tmp}/o.obj"], 2, "TEE-E093",
              setup=[setup])


# ----------------------------------------------------------------------------- programs, builds, usage

def programs(c: Corpus):
    cb = ["--codebook", "{examples}/boxes.codebook.json"]
    c.add("tee-5000-E0", "5,000 E0 within the checker's limits (was 60 s and 3.8 GB)",
          ["tee-check", "{case}", *cb, "--build"], 1, "TEE-E086",
          data="%TEE 1.0\n%seed pillow\n" + " ".join(["E0"] * 5000) + "\n", suffix=".tee")
    c.add("tee-5000-E0-build", "5,000 E0 with teemesh build", ["teemesh", "build", "{case}", *cb, "-o",
          "{tmp}/o.obj"], 1, "TEE-E086", data="%TEE 1.0\n%seed pillow\n" + " ".join(["E0"] * 5000) + "\n",
          suffix=".tee")
    c.add("tee-5000-E0-render", "5,000 E0 with render --steps", ["teemesh", "render", "{case}", "--steps", *cb,
          "-o", "{tmp}/o.png"], 1, "TEE-E086", data="%TEE 1.0\n%seed pillow\n" + " ".join(["E0"] * 5000) + "\n",
          suffix=".tee")
    c.add("tee-binary", "binary bytes as a program", ["tee-check", "{case}"], 1, "TEE-E0",
          data=bytes(range(256)) * 8, suffix=".tee")
    c.add("tee-huge-index", "E with a 30-digit index", ["tee-check", "{case}", *cb], 1, "TEE-E",
          data="%TEE 1.0\n%seed pillow\nE" + "9" * 30 + "\n", suffix=".tee")
    c.add("tee-seed-mesh-without-seed", "a %seed mesh program built without --seed",
          ["tee-check", "{case}", *cb, "--build"], 1, "TEE-E094",
          data="%TEE 1.0\n%seed mesh sha256:" + "0" * 64 + " faces 0 ref 0\nE0\n", suffix=".tee")
    c.add("tee-fifo", "a FIFO program (used to hang)", ["tee-check", "{tmp}/p.tee"], 2, "not a regular file",
          setup=["fifo p.tee"])
    c.add("tee-fifo-build", "a FIFO program with teemesh build", ["teemesh", "build", "{tmp}/p.tee", *cb, "-o",
          "{tmp}/o.obj"], 2, "TM-INPUT", setup=["fifo p.tee"])
    c.add("tee-dev-zero", "/dev/zero as the program", ["tee-check", "{tmp}/p.tee"], 2, "not a regular file",
          setup=["symlink p.tee /dev/zero"])
    c.add("tee-sparse-20mb", "a 20 MB program of NULs (sparse)", ["tee-check", "{tmp}/p.tee"], 1, "TEE-E080",
          setup=["sparse p.tee 20000000"])
    for flag, value in (("--max-file-bytes", "1e23"), ("--max-file-bytes", "9" * 30), ("--max-tokens", "0"),
                        ("--max-build-work", "-5"), ("--codebook-size", "0")):
        c.add(f"tee-flag{flag}-{value[:8]}", f"tee-check {flag} {value}", ["tee-check", "{examples}/arm.tee",
              flag, value], 2, "error")
    mesh = ["teemesh", "render", "{examples}/cube.obj", "-o", "{tmp}/o.png"]
    for name, extra, code in (("size-8192", ["--size", "8192,8192"], "--max-pixels"),
                              ("size-zero", ["--size", "0,5"], "--size"), ("size-nan", ["--size", "nan,5"], "--size"),
                              ("view-nan", ["--view", "nan,nan"], "--view"),
                              ("view-inf", ["--view", "inf,0"], "--view"),
                              ("view-overflow", ["--view", "1e400,0"], "--view"),
                              ("frames-zero", ["--frames", "0"], "--frames"),
                              ("frames-negative", ["--frames", "-5"], "--frames"),
                              ("max-pixels-zero", ["--max-pixels", "0"], "--max-pixels")):
        c.add(f"render-{name}", f"render {' '.join(extra)}", mesh + extra, 2, code)
    c.add("render-frames-500", "render --steps --frames 500 --size 400,400 (was 10 GB)",
          ["teemesh", "render", "{examples}/arm.tee", "--steps", *cb, "-o", "{tmp}/o.png", "--frames", "500",
           "--size", "400,400"], 2, "--max-pixels")
    c.add("render-dev-null-force", "render onto /dev/null with --force (replaced the device)",
          mesh[:3] + ["-o", "/dev/null", "--force"], 2, "not a regular file")
    c.add("render-fifo-force", "render onto a FIFO with --force", mesh[:3] + ["-o", "{tmp}/o.png", "--force"], 2,
          "not a regular file", setup=["fifo o.png"], unchanged=["o.png"])
    c.add("render-existing", "render onto an existing file without --force", mesh, 2, "exists",
          setup=["file o.png"], unchanged=["o.png"])
    build = ["teemesh", "build", "{examples}/arm.tee", *cb]
    c.add("build-faces-huge", "build --on with --faces 99999999999999999999",
          [*build, "--on", "{examples}/cube.obj", "--faces", "9" * 20, "--ref-vertex", "0", "-o", "{tmp}/o.obj"], 2,
          "--faces")
    c.add("build-ref-negative", "build --ref-vertex -5", [*build, "--on", "{examples}/cube.obj", "--faces", "0",
          "--ref-vertex", "-5", "-o", "{tmp}/o.obj"], 2, "--ref-vertex")
    c.add("build-ref-range", "build --ref-vertex past the vertices", [*build, "--on", "{examples}/cube.obj",
          "--faces", "0", "--ref-vertex", "99", "-o", "{tmp}/o.obj"], 2, "--ref-vertex")
    c.add("build-fifo-force", "build onto a FIFO with --force", [*build, "-o", "{tmp}/o.obj", "--force"], 2,
          "not a regular file", setup=["fifo o.obj"], unchanged=["o.obj"])
    c.add("build-existing", "build onto an existing file", [*build, "-o", "{tmp}/o.obj"], 2, "exists",
          setup=["file o.obj"], unchanged=["o.obj"])
    c.add("tee-check-out-dev-null", "tee-check --out a link to /dev/null, --force", ["tee-check",
          "{examples}/arm.tee", *cb, "--build", "--out", "{tmp}/o.obj", "--force"], 2, "not a regular file",
          setup=["symlink o.obj /dev/null"])
    dec = ["teemesh", "decompose", "{examples}/cube.obj", "-o", "{tmp}/o.tee"]
    for value in ("0", "-5", "1000000"):
        c.add(f"decompose-orders{value}", f"decompose --orders {value} (1000000 never ended)",
              [*dec, "--orders", value], 2, "--orders")
    c.add("decompose-order-file-exists", "decompose --orders 3 with OUT.order2.tee present (was overwritten)",
          [*dec, "--orders", "3"], 2, "exists", setup=["file o.order2.tee"], unchanged=["o.order2.tee"])
    c.add("roundtrip-seed-huge", "roundtrip --seed of 30 digits", ["teemesh", "roundtrip", "{examples}/cube.obj",
          "--seed", "9" * 30], 2, "--seed")
    c.add("dataset-levels-9", "dataset --levels 9 (10^8 faces)", ["teemesh", "dataset", "hands", "--n", "1",
          "--out", "{tmp}/d", "--levels", "9"], 2, "--levels")
    c.add("conformance-timeout-nan", "tee-conformance --timeout nan", ["tee-conformance", "--impl", "reference",
          "--timeout", "nan"], 2, "--timeout")
    suite = {"manifest.json": json.dumps({"cases": [{"name": "valid/x/one", "category": "x", "path": "one.tee",
                                                     "expected": "one.json", "valid": True}]}),
             "one.tee": "%TEE 1.0\n%seed pillow\nE0\n", "one.json": "{}\n"}
    c.add("conformance-protocol-violation", "an implementation that prints nothing (was 'built an invalid file')",
          ["tee-conformance", "--impl", "false", "--suite", "{case}"], 1, "no JSON object on stdout", folder=suite)
    c.add("tee-check-seed-unused", "tee-check --seed MESH for a %seed pillow program (was silently ignored)",
          ["tee-check", "{examples}/arm.tee", *cb, "--build", "--seed", "{examples}/cube.obj"], 0, "is unused")
    c.add("sample-out-unwritable", "sample --out under a device (the model loaded for 24 s first)",
          ["teemesh", "sample", "--model", "{tmp}", "--n", "1", "--out", "/dev/null/samples"], 2,
          "not a writable folder")


# ----------------------------------------------------------------------------- folders

def folders(c: Corpus):
    prog = "%TEE 1.0\n%codebook sha256:" + "0" * 64 + " 3\n%seed pillow\nE0\n"
    index = {"codebook": "sha256:" + "0" * 64, "k": 3}
    for name, fault, files in (("index-dotdot", "an index entry ../outside.tee", ["../outside.tee"]),
                               ("index-absolute", "an absolute index entry /etc/hostname", ["/etc/hostname"]),
                               ("index-dev-zero", "an index entry /dev/zero (12 GB in 60 s)", ["/dev/zero"]),
                               ("index-not-string", "an index entry that is a number", [7])):
        c.add(name, fault, ["teemesh", "prepare", "{case}", "--out", "{tmp}/p"], 2, "TM-LEARN",
              folder={"index.json": json.dumps({**index, "programs": [{"name": "a", "split": "train",
                                                                        "files": files}]}), "a.tee": prog})
    c.add("index-deep", "an index.json nested 100,000 deep", ["teemesh", "prepare", "{case}", "--out", "{tmp}/p"], 2,
          "TM-LEARN", folder={"index.json": "[" * 100_000 + "]" * 100_000})
    c.add("index-junk", "an index.json that is not JSON", ["teemesh", "prepare", "{case}", "--out", "{tmp}/p"], 2,
          "TM-LEARN", folder={"index.json": "{programs"})
    for name, fault, text in (("manifest-deep", "a manifest.json nested 100,000 deep", "[" * 100_000 + "]" * 100_000),
                              ("manifest-junk", "a manifest.json that is not JSON", "{"),
                              ("manifest-bigint", "a manifest.json with a 5000-digit number", '{"n": ' + "9" * 5000 + "}")):
        c.add(name, fault, ["teemesh", "codebook", "decompose", "{case}"], 2, "TM-DATA", folder={"manifest.json": text})
    c.add("suite-junk", "a conformance suite whose manifest is junk", ["tee-conformance", "--impl", "reference",
          "--suite", "{case}"], 2, "tee-conformance", folder={"manifest.json": "[" * 100_000})


def learning(c: Corpus):
    """Prepared folders for ``train`` and model folders for ``sample``, each with one fault."""
    meta = {"format": "teemesh.prepare/1", "tokenizer": "digit", "dtype": "uint16", "vocab_size": 20,
            "bos_token_id": 1, "eos_token_id": 2, "pad_token_id": 0, "codebook": "sha256:" + "0" * 64, "k": 3,
            "header": "%TEE 1.0\n%seed pillow", "max_sample_tokens": 16,
            "splits": {"train": {"tokens": 16, "words": 8}, "val": {"tokens": 16, "words": 8}}}
    tokens = np.array([1, 5, 6, 2] * 4, dtype="<u2").tobytes()
    good = {"meta.json": json.dumps(meta), "train.bin": tokens, "val.bin": tokens}
    train = ["teemesh", "train", "{case}", "--out", "{tmp}/m", "--steps", "1", "--quiet"]
    for name, fault, change in (
            ("prep-meta-junk", "a meta.json that is not JSON", {"meta.json": "{"}),
            ("prep-meta-deep", "a meta.json nested 100,000 deep", {"meta.json": "[" * 100_000 + "]" * 100_000}),
            ("prep-meta-keys", "a meta.json without its keys", {"meta.json": json.dumps({"format": meta["format"]})}),
            ("prep-vocab-zero", "a vocabulary of 0", {"meta.json": json.dumps({**meta, "vocab_size": 0})}),
            ("prep-dtype", "a float64 dtype", {"meta.json": json.dumps({**meta, "dtype": "float64"})}),
            ("prep-eos-range", "an eos id past the vocabulary", {"meta.json": json.dumps({**meta, "eos_token_id": 99})}),
            ("prep-bin-odd", "an odd-sized train.bin", {"train.bin": tokens[:7]}),
            ("prep-bin-ids", "token ids past the vocabulary", {"train.bin": np.full(8, 60000, "<u2").tobytes()}),
            ("prep-no-tokenizer", "no tokenizer folder (said it could not reach huggingface.co)", {}),
            ("prep-tokenizer-junk", "a junk tokenizer.json", {"tokenizer/tokenizer.json": "{junk",
                                                               "tokenizer/tokenizer_config.json": "{}"})):
        c.add(name, fault, train, 2, "TM-LEARN", folder={**good, **change})
    model = {"format": "teemesh.model/1", "codebook": "sha256:" + "0" * 64, "k": 3, "tokenizer": "digit",
             "header": "%TEE 1.0\n%seed pillow", "max_length": 32, "bos_token_id": 1, "eos_token_id": 2,
             "pad_token_id": 0}
    config = json.dumps({"model_type": "llama", "vocab_size": 20, "hidden_size": 8, "num_hidden_layers": 1,
                         "num_attention_heads": 2, "intermediate_size": 16})
    sample = ["teemesh", "sample", "--model", "{case}", "--n", "1", "--out", "{tmp}/s"]
    for name, fault, files in (
            ("model-meta-junk", "a teemesh.json that is not JSON", {"teemesh.json": "{"}),
            ("model-meta-keys", "a teemesh.json with k a string", {"teemesh.json": json.dumps({**model, "k": "3"})}),
            ("model-eos-string", "a bad eos id", {"teemesh.json": json.dumps({**model, "eos_token_id": "x"})}),
            ("model-config-junk", "a config.json that is not JSON", {"teemesh.json": json.dumps(model),
                                                                      "config.json": "{"}),
            ("model-weights-junk", "junk safetensors", {"teemesh.json": json.dumps(model), "config.json": config,
                                                        "model.safetensors": b"\xff" * 64}),
            ("model-weights-truncated", "truncated safetensors", {"teemesh.json": json.dumps(model),
                                                                  "config.json": config,
                                                                  "model.safetensors": b"\x40" + bytes(7) + b"{"})):
        c.add(name, fault, sample, 2, "TM-LEARN", folder=files)
    for name, fault, data in (("gguf-bad-header", "a GGUF file with a bad header", b"GGUF" + bytes(range(60))),
                              ("gguf-not-gguf", "a .gguf file that is text", b"hello\n"),
                              ("gguf-huge-count", "a GGUF header declaring 2**63 tensors",
                               b"GGUF" + struct.pack("<IQQ", 3, 2**63 - 1, 2**63 - 1))):
        c.add(name, fault, ["teemesh", "convert-gguf", "{case}", "--out", "{tmp}/g"], 2, "TM-LEARN", data=data,
              suffix=".gguf")


def build_corpus() -> Corpus:
    c = Corpus()
    meshes(c)
    codebooks(c)
    programs(c)
    folders(c)
    learning(c)
    return c


def write_cases(corpus: Corpus, out: Path) -> None:
    """The case files under ``out`` (replacing what was there)."""
    if out.exists():
        shutil.rmtree(out)
    for rel, data in corpus.files.items():
        path = out / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)


def manifest_text(corpus: Corpus) -> str:
    return json.dumps({"format": "teemesh.hostile-corpus/1", "cases": corpus.cases}, indent=1, sort_keys=True) + "\n"


def main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=CASES, help="folder of the case files (default: cases/)")
    parser.add_argument("--check", action="store_true", help="only check that manifest.json is up to date")
    args = parser.parse_args(argv)
    c = build_corpus()
    text = manifest_text(c)
    if args.check:
        same = MANIFEST.read_text() == text
        print(f"{len(c.cases)} cases, {len(c.files)} files: manifest.json " + ("up to date" if same else "DIFFERS"))
        return 0 if same else 1
    write_cases(c, args.out)
    MANIFEST.write_text(text)
    print(f"{len(c.cases)} cases, {len(c.files)} files -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
