"""The parse and sort kernels against their brute-force twins (tests/readers/naive.py)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from collisio.readers import _kernels as K
from collisio.readers._parse import digits_of, new_buffers, resolve_fallbacks

from .naive import naive_parse_table, naive_sort_columns

NUM4 = np.zeros(4, np.uint8)  # four number columns, no text column


def kernel_parse(text: bytes, nrows: int, ncols: int):
    buf = np.frombuffer(text, dtype=np.uint8)
    out, maxmant, fs, fe, ff = new_buffers(nrows, ncols)
    status, rows, pos, nfb = K.parse_table(
        buf, 0, 0, nrows, ncols, out, maxmant, fs, fe, ff, 0, np.zeros(ncols, np.uint8)
    )
    digits = digits_of(maxmant)
    resolve_fallbacks(text, 0, out, digits, nrows, fs[:nfb], fe[:nfb], ff[:nfb])
    return status, rows, pos, nfb, out, digits


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return np.array_equal(a.view(np.int64), b.view(np.int64))


HARD = [
    "0",
    "-0",
    "+0",
    "0.0",
    "1",
    "-1",
    "1e0",
    "1E+00",
    "100",
    "0.5",
    ".5",
    "5.",
    "-.25",
    "0.0005",
    "0.000554255",
    "6.02214076e23",
    "1.7976931348623157e308",
    "2.2250738585072014e-308",
    "4.9406564584124654e-324",
    "5e-324",
    "1e23",
    "8.98846567431158e307",
    "1e22",
    "1e-22",
    "1.23456789012345e-05",
    "1.23456789012345e+22",
    "1.23456789012345e+30",
    "9.87654321098765e-30",
    "0.1",
    "0.2",
    "0.3",
    "123456789012345678",
    "12345678901234567890123",
    "9007199254740993",
    "0.00000000000000000000000000001",
    "1.0000000000000002",
    "2.5e+37",
    "3e37",
    "1e-5",
    "0.025000000000000001",
    "-9.81",
    "7.000000000000001e-05",
    "1.5e-320",
]


def test_hard_tokens_equal_python_float_bit_for_bit():
    text = ("\n".join(HARD) + "\n").encode()
    status, rows, pos, nfb, out, digits = kernel_parse(text, len(HARD), 1)
    assert (status, rows, pos) == (K.OK, len(HARD), len(text))
    expected = np.array([float(t) for t in HARD])
    assert same_bits(out, expected)  # -0 keeps its sign
    assert nfb > 0  # the general path was exercised
    assert digits[0] == 23  # "12345678901234567890123"


def test_fast_path_covers_g_and_15g_without_fallback():
    # %g: any magnitude down to 1e-16; %.15g: |v| >= 1e-7 (its decimal exponent q >= -22)
    rng = np.random.default_rng(1)
    sign = rng.choice([-1.0, 1.0], 3000)
    vals = sign * rng.uniform(1, 10, 3000) * 10.0 ** rng.integers(-7, 3, 3000)
    for fmt, want in (("%g", 6), ("%.15g", 15)):
        text = "".join(f"{fmt % v}\n" for v in vals).encode()
        status, _, _, nfb, out, digits = kernel_parse(text, vals.size, 1)
        assert status == K.OK
        assert nfb == 0
        assert same_bits(out, np.array([float(fmt % v) for v in vals]))
        assert digits[0] == want


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1, max_size=60),
    st.sampled_from(["%g", "%.6e", "%.12g", "%.15g", "%.17g", "%r", "%.20e", "%.3f"]),
)
def test_any_float_any_format_matches_naive_twin(values, fmt):
    ncols = 3
    values = values + [0.0] * (-len(values) % ncols)
    toks = [repr(v) if fmt == "%r" else fmt % v for v in values]
    assume(all(np.isfinite(float(t)) for t in toks))  # %.15g of 1.797e308 reads as inf
    lines = [" ".join(toks[i : i + ncols]) for i in range(0, len(toks), ncols)]
    text = ("\n".join(lines) + "\n").encode()
    nrows = len(lines)
    status, rows, _, _, out, digits = kernel_parse(text, nrows, ncols)
    want, want_digits = naive_parse_table(text, ncols)
    assert status == K.OK and rows == nrows
    assert same_bits(out, want)
    np.testing.assert_array_equal(digits, want_digits)


@pytest.mark.parametrize(
    ("text", "status", "rows", "pos"),
    [
        (b"1 2 3\n4 5\n", K.ERR_FEW_COLUMNS, 1, 9),
        (b"1 2 3\n4 5 6 7\n", K.ERR_MANY_COLUMNS, 1, 12),
        (b"1 2 3\n4 nan 6\n", K.ERR_BAD_NUMBER, 1, 8),
        (b"1 2 3\n4 -inf 6\n", K.ERR_BAD_NUMBER, 1, 8),
        (b"1 2 3\n4 5x 6\n", K.ERR_BAD_CHAR, 1, 9),
        (b"1 2 3\n4 1e 6\n", K.ERR_BAD_NUMBER, 1, 8),
        (b"1 2 3\n", K.ERR_EOF, 1, 6),
    ],
)
def test_errors_report_status_row_and_byte(text, status, rows, pos):
    got = kernel_parse(text, 2, 3)[:3]
    assert got == (status, rows, pos)


def test_resume_across_buffers_gives_the_same_table():
    rng = np.random.default_rng(2)
    vals = rng.normal(size=(50, 4))
    lines = [" ".join(f"{v:.15g}" for v in row) + "\n" for row in vals]
    whole = "".join(lines).encode()
    out, maxmant, fs, fe, ff = new_buffers(50, 4)
    first = "".join(lines[:20]).encode()
    rest = "".join(lines[20:]).encode()
    st1 = K.parse_table(
        np.frombuffer(first, np.uint8), 0, 0, 50, 4, out, maxmant, fs, fe, ff, 0, NUM4
    )
    assert st1[:3] == (K.ERR_EOF, 20, len(first))
    st2 = K.parse_table(
        np.frombuffer(rest, np.uint8), 0, 20, 50, 4, out, maxmant, fs, fe, ff, 0, NUM4
    )
    assert st2[:2] == (K.OK, 50)
    assert same_bits(out, naive_parse_table(whole, 4)[0])


@pytest.mark.parametrize("kind", ["dense", "sparse", "sorted"])
def test_sort_matches_argsort_twin(kind):
    rng = np.random.default_rng(3)
    n, ncols = 1000, 5
    ids = {
        "dense": rng.permutation(n) + 1,
        "sparse": rng.choice(10**9, n, replace=False),
        "sorted": np.arange(n) * 3 + 7,
    }[kind].astype(np.float64)
    table = rng.normal(size=(n, ncols))
    table[:, 1] = ids
    values = np.ascontiguousarray(table.T).ravel()  # column-major, as parse_table writes
    got, dup, _ = K.sort_columns_by_id(values, n, ncols, 1)
    assert not dup
    np.testing.assert_array_equal(got, naive_sort_columns(values, n, ncols, 1))
    np.testing.assert_array_equal(got.T, table[np.argsort(ids)])


@pytest.mark.parametrize("sparse", [False, True])
def test_sort_reports_a_repeated_id(sparse):
    ids = np.array([5.0, 3.0, 9.0, 3.0]) * (10**8 if sparse else 1)
    values = np.concatenate([ids, np.arange(4.0)])  # column-major: ids, then column 1
    _, dup, value = K.sort_columns_by_id(values, 4, 2, 0)
    assert dup and value == 3.0 * (10**8 if sparse else 1)


@pytest.mark.parametrize("kind", ["dense", "sparse"])
def test_id_permutation_is_a_stable_argsort(kind):
    """The one id order of both readers (sort_columns_by_id, the block kernel)."""
    rng = np.random.default_rng(8)
    n = 300
    ids = (rng.permutation(n) + 1 if kind == "dense"
           else rng.choice(10**9, n, replace=False)).astype(np.float64)
    perm = np.empty(n, dtype=np.int64)
    assert K.id_permutation(ids, perm) == -1
    np.testing.assert_array_equal(perm, np.argsort(ids, kind="stable"))
    ids[17] = ids[200]  # a repeated id: the row of one of its copies
    assert ids[K.id_permutation(ids, perm)] == ids[200]


@settings(max_examples=3000, deadline=None)
@given(st.integers(1, 10**19 - 1), st.integers(-345, 310))
def test_eisel_lemire_is_correctly_rounded_or_abstains(mant, q):
    v = K.eisel_lemire(np.uint64(mant), q)
    if v == v:  # NaN = undecided: the caller falls back to float()
        assert v == float(f"{mant}e{q}")


def test_eisel_lemire_decides_nearly_all_normal_round_trip_values():
    rng = np.random.default_rng(4)
    vals = np.abs(rng.normal(size=20000)) * 10.0 ** rng.integers(-300, 300, 20000)
    undecided = 0
    for x in vals:
        text = f"{x:.17e}"
        m, e = text.split("e")
        mant, q = int(m.replace(".", "")), int(e) - 17
        v = K.eisel_lemire(np.uint64(mant), q)
        if v != v:
            undecided += 1
        else:
            assert v == float(text)
    assert undecided < 0.01 * vals.size


def test_17g_dump_needs_few_fallbacks():
    rng = np.random.default_rng(5)
    vals = rng.normal(size=5000) * 10.0 ** rng.integers(-12, 3, 5000)
    text = "".join(f"{v:.17g}\n" for v in vals).encode()
    status, _, _, nfb, out, digits = kernel_parse(text, vals.size, 1)
    assert status == K.OK and digits[0] == 17
    assert nfb < 0.01 * vals.size
    assert same_bits(out, np.array([float(f"{v:.17g}") for v in vals]))


@settings(max_examples=500, deadline=None)
@given(st.integers(0, 2**64 - 1), st.integers(0, 2**64 - 1))
def test_mul64_is_the_full_128_bit_product(a, b):
    hi, lo = K._mul64(np.uint64(a), np.uint64(b))
    assert (int(hi) << 64) | int(lo) == a * b  # Python ints are the twin


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 2**64 - 1))
def test_clz64_counts_leading_zero_bits(x):
    assert K._clz64(np.uint64(x)) == 64 - x.bit_length()


def test_power_table_is_truncated_normalised_powers_of_ten():
    hi, lo = K._power_table()
    for q in (-348, -27, -1, 0, 1, 27, 55, 347):
        m = (int(hi[q + 348]) << 64) | int(lo[q + 348])
        assert 1 << 127 <= m < 1 << 128
        # m * 2**e <= 10**q < (m + 1) * 2**e for the e that normalises m
        if q >= 0:
            e = (10**q).bit_length() - 128
            lo_ok = m * 2**e <= 10**q if e >= 0 else m <= 10**q * 2**-e
            hi_ok = 10**q < (m + 1) * 2**e if e >= 0 else 10**q * 2**-e < m + 1
        else:
            d = 10**-q
            e = -(d.bit_length() + 127)  # 10**q = 1/d, and 2**127 <= 2**-e / d < 2**128
            lo_ok = m * d <= 2**-e
            hi_ok = 2**-e < (m + 1) * d
        assert lo_ok and hi_ok, q
