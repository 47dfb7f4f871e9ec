"""TEE header directives (SPEC.md section 4): each header code with its exact position."""

import pytest

from teemesh.tee import Codebook, Seed, check, parse

SHA = "9f86d081884c7d659a2feaa0c55ad015a3bf4f1b2b0b822cd15d6c15b0f00a08"
SHA2 = "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"


def diags(src, **kw):
    return [(d.code, d.line, d.col) for d in check(src, **kw).diagnostics]


@pytest.mark.parametrize("src,expected", [
    ("", [("TEE-E020", 1, 1)]),
    ("# only a comment\n\n  \n", [("TEE-E020", 1, 1)]),
    ("\n\n%seed cube\n%TEE 1.0\n", [("TEE-E020", 3, 1)]),
    ("%seed cube\nE1\n", [("TEE-E020", 1, 1)]),
    ("  E1 E2\n", [("TEE-E020", 1, 3)]),
    ("%TEE\n%seed cube\n", [("TEE-E021", 1, 1)]),
    ("%TEE 1\n%seed cube\n", [("TEE-E021", 1, 6)]),
    ("%TEE 1.0.0\n%seed cube\n", [("TEE-E021", 1, 6)]),
    ("%TEE 1.00\n%seed cube\n", [("TEE-E021", 1, 6)]),
    ("%TEE v1.0\n%seed cube\n", [("TEE-E021", 1, 6)]),
    ("%TEE 1.0 x\n%seed cube\n", [("TEE-E021", 1, 6)]),
    ("%TEE 2.0\n%seed cube\n", [("TEE-E022", 1, 6)]),
    ("%TEE 1.2\n%seed cube\n", [("TEE-E022", 1, 6)]),
    ("%TEE 1.0\n%seed cube\n%author me\n", [("TEE-E023", 3, 1)]),
    ("%TEE 1.0\n%seed cube\n%\n%%\n", [("TEE-E023", 3, 1), ("TEE-E023", 4, 1)]),
    ("%TEE 1.0\n%Seed cube\n%seed cube\n", [("TEE-E023", 2, 1)]),
    ("%TEE 1.0\n%seed cube\n%seed cube\n", [("TEE-E024", 3, 1)]),
    ("%TEE 1.0\n%TEE 1.0\n%seed cube\n", [("TEE-E024", 2, 1)]),
    (f"%TEE 1.0\n%codebook sha256:{SHA} 3\n%seed cube\n%codebook sha256:{SHA} 3\n", [("TEE-E024", 4, 1)]),
    ("%TEE 1.0\n\t%seed cube\n", [("TEE-E025", 2, 2)]),
    (" %TEE 1.0\n%seed cube\n", [("TEE-E025", 1, 2)]),
    ("%TEE 1.0\n%seed cube\nE1\n%seed cube\n", [("TEE-E026", 4, 1)]),
    ("%TEE 1.0\n%seed cube\nE1 %seed cube E2 E3\nE4\n", [("TEE-E026", 3, 4)]),
    ("%TEE 1.0\n%seed\n", [("TEE-E027", 2, 1)]),
    ("%TEE 1.0\n%seed cube cube\n", [("TEE-E027", 2, 12)]),
    ("%TEE 1.0\n%seed pillow %codebook\n", [("TEE-E027", 2, 14)]),
    (f"%TEE 1.0\n%codebook sha256:{SHA}\n%seed cube\n", [("TEE-E027", 2, 1)]),
    (f"%TEE 1.0\n%codebook sha256:{SHA} 3 4\n%seed cube\n", [("TEE-E027", 2, 85)]),
    (f"%TEE 1.0\n%codebook sha256:{SHA} three\n%seed cube\n", [("TEE-E027", 2, 83)]),
    ("%TEE 1.0\n%seed mesh faces 1 ref 2\n", [("TEE-E027", 2, 12)]),
    (f"%TEE 1.0\n%seed mesh sha256:{SHA} 1 ref 2\n", [("TEE-E027", 2, 84)]),
    (f"%TEE 1.0\n%seed mesh sha256:{SHA} faces 1 2\n", [("TEE-E027", 2, 92)]),
    (f"%TEE 1.0\n%seed mesh sha256:{SHA} faces 1 ref\n", [("TEE-E027", 2, 92)]),
    (f"%TEE 1.0\n%seed mesh sha256:{SHA} faces 1 ref 2 3\n", [("TEE-E027", 2, 98)]),
    (f"%TEE 1.0\n%seed mesh sha256:{SHA} faces x ref 2\n", [("TEE-E027", 2, 90)]),
    (f"%TEE 1.0\n%codebook sha256:{SHA} E3\n%seed cube\n", [("TEE-E027", 2, 83)]),
    (f"%TEE 1.0\n%seed mesh sha256:{SHA} faces E1 ref 2\n", [("TEE-E027", 2, 90)]),
    (f"%TEE 1.0\n%seed mesh sha256:{SHA} faces 1 ref P3\n", [("TEE-E027", 2, 96)]),
    (f"%TEE 1.0\n%seed mesh sha256:{SHA} faces 1 ref E-3\n", [("TEE-E027", 2, 96)]),
    ("%TEE 1.0\n%codebook sha256:abc 3\n%seed cube\n", [("TEE-E028", 2, 11)]),
    (f"%TEE 1.0\n%codebook sha256:{SHA.upper()} 3\n%seed cube\n", [("TEE-E028", 2, 11)]),
    (f"%TEE 1.0\n%codebook SHA256:{SHA} 3\n%seed cube\n", [("TEE-E028", 2, 11)]),
    (f"%TEE 1.0\n%codebook {SHA} 3\n%seed cube\n", [("TEE-E028", 2, 11)]),
    (f"%TEE 1.0\n%seed mesh md5:{SHA[:32]} faces 1 ref 2\n", [("TEE-E028", 2, 12)]),
    (f"%TEE 1.0\n%codebook sha256:{SHA} 0\n%seed cube\n", [("TEE-E029", 2, 83)]),
    ("%TEE 1.0\n", [("TEE-E030", 1, 9)]),
    ("%TEE 1.0\n\nE1 E2\n", [("TEE-E030", 3, 1)]),
    ("%TEE 1.0\n%seed sphere\n", [("TEE-E031", 2, 7)]),
    (f"%TEE 1.0\n%seed mesh sha256:{SHA} faces ref 2\n", [("TEE-E032", 2, 90)]),
    (f"%TEE 1.0\n%seed mesh sha256:{SHA} faces\n", [("TEE-E032", 2, 84)]),
    (f"%TEE 1.0\n%seed mesh sha256:{SHA} faces 4 5 4 5 ref 2\n", [("TEE-E033", 2, 94), ("TEE-E033", 2, 96)]),
    (f"%TEE 1.0\n%seed mesh sha256:{SHA} faces 01 ref 2\n", [("TEE-E005", 2, 90)]),
    (f"%TEE 1.0\n%seed mesh sha256:{SHA} faces 1 ref -2\n", [("TEE-E007", 2, 96)]),
])
def test_header_codes_and_positions(src, expected):
    assert diags(src) == expected


def test_header_tree():
    src = f"# c\n%TEE 1.0 # v\n%seed mesh sha256:{SHA}\tfaces 3 1 2  ref 7\n%codebook sha256:{SHA2} 20000\n"
    p = parse(src).program
    assert p.header.version == "1.0"
    assert p.header.seed == Seed("mesh", SHA, (3, 1, 2), 7)
    assert p.header.codebook == Codebook(SHA2, 20000)
    assert p.steps == ()
    assert (p.header.seed.pos.line, p.header.codebook.pos.line) == (3, 4)


@pytest.mark.parametrize("kind", ["cube", "pillow"])
def test_builtin_seeds(kind):
    p = parse(f"%TEE 1.0\n%seed {kind}\n").program
    assert p.header.seed == Seed(kind) and p.header.codebook is None


def test_codebook_given_to_checker():
    src = f"%TEE 1.0\n%codebook sha256:{SHA2} 30\n%seed cube\nE29\n"
    assert check(src, codebook_size=30, codebook_sha256=SHA2).valid
    assert diags(src, codebook_size=20) == [("TEE-E034", 2, 1)]
    assert diags(src, codebook_sha256=SHA) == [("TEE-E034", 2, 1)]
    # without a directive the given size bounds E<k>
    assert diags("%TEE 1.0\n%seed cube\nE19 E20\n", codebook_size=20) == [("TEE-E060", 3, 5)]


def test_one_fault_one_diagnostic():
    # a malformed %seed still counts as present: no TEE-E030 on top of it
    assert diags("%TEE 1.0\n%seed sphere\n") == [("TEE-E031", 2, 7)]
    # without %TEE there is no TEE-E030 either
    assert diags("E1\n") == [("TEE-E020", 1, 1)]
    # an unsupported version does not stop the body checks
    assert diags("%TEE 2.0\n%seed cube\nE1 P2 Re\n") == [("TEE-E022", 1, 6), ("TEE-E061", 3, 4)]


def test_messages_and_hints():
    d = check("%TEE 1.0\n%seed cube\n%seed cube\n").diagnostics[0]
    assert d.message == "second %seed directive (the first is on line 2)"
    d = check("%TEE 1.0\n%Codebook x\n%seed cube\n").diagnostics[0]
    assert d.hint == "directive names are case-sensitive: write %codebook"
    d = check(f"%TEE 1.0\n%codebook sha256:{SHA.upper()} 3\n%seed cube\n").diagnostics[0]
    assert d.hint == "write the hexadecimal digits in lower case"
