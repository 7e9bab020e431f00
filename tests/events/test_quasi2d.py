"""Contact search on quasi-2D systems (one cell layer along the thin axis) against brute force.

A silo slab 1.1 d deep has a particle extent below two cut-offs along the thin
axis, so the cell grid has a single layer there and the half stencil keeps only
the in-plane strips.  These twins cover that path: dense jittered triangular
packings (many contacts, many near-misses), each axis as the thin one, and
periodic in-plane axes (wrapped neighbour cells) and a periodic thin axis
(one layer: minimum image per pair), with positions outside the box along
periodic axes.
"""

from __future__ import annotations

import numpy as np
import pytest

from collisio.events.kernels import ContactWorkspace, find_contacts

from . import naive

D = 1e-3  # diameter, m


def _slab(seed, n, thin, depth, periodic, poly, jitter=0.04):
    """A jittered triangular packing in the plane normal to axis ``thin``.

    Returns positions (n, 3), radii (n,) and the box (3, 2), m.  The box along
    the thin axis is ``depth``; in-plane it fits the packing exactly, so a
    periodic in-plane axis closes the lattice through the wrap.
    """
    rng = np.random.default_rng(seed)
    ncol = int(np.ceil(np.sqrt(n)))
    # even row count so that a periodic axis across rows closes the lattice
    nrow = 2 * int(np.ceil(n / ncol / 2))
    k = np.arange(ncol * nrow)[:n]
    a = 0.985 * D  # lattice spacing: most neighbours overlap, the jitter parts some
    u = (k % ncol + 0.5 * ((k // ncol) % 2)) * a
    v = (k // ncol) * a * np.sqrt(3) / 2
    plane = [a for a in range(3) if a != thin]
    pos = np.empty((n, 3))
    pos[:, plane[0]] = u
    pos[:, plane[1]] = v
    pos[:, thin] = 0.5 * depth
    pos += rng.normal(0.0, jitter * D, (n, 3))
    box = np.zeros((3, 2))
    box[plane[0]] = [-0.25 * a, (ncol - 0.25) * a]
    box[plane[1]] = [-0.5 * a, (nrow * np.sqrt(3) / 2 - 0.5) * a]
    box[thin] = [0.0, depth]
    for a in range(3):
        if periodic[a]:
            # some centres outside the box: the kernel wraps them
            length = box[a, 1] - box[a, 0]
            pos[: n // 4, a] += length * rng.choice([-1.0, 1.0], n // 4)
    r = 0.5 * D * (rng.uniform(0.9, 1.05, n) if poly else np.ones(n))
    return pos, r, box


def _assert_equal_to_brute_force(pos, r, box, periodic, margin=0.0, workspace=None,
                                 min_pairs=None):
    got = find_contacts(pos, r, box, periodic, margin, workspace=workspace)
    want = naive.contacts(pos, r, box, periodic, margin)
    # a dense packing: more contacts than particles, unless told otherwise
    assert len(want[0]) > (pos.shape[0] if min_pairs is None else min_pairs)
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])
    np.testing.assert_allclose(got[2], want[2], rtol=0, atol=1e-15)
    np.testing.assert_allclose(got[3], want[3], rtol=0, atol=1e-15)
    np.testing.assert_allclose(got[4], want[4], rtol=0, atol=1e-12)
    return got


@pytest.mark.parametrize("thin", [0, 1, 2])
@pytest.mark.parametrize("inplane_periodic", [(False, False), (False, True), (True, True)])
@pytest.mark.parametrize("poly", [False, True])
def test_quasi2d_slab_equals_brute_force(thin, inplane_periodic, poly):
    plane = [a for a in range(3) if a != thin]
    periodic = [False, False, False]
    periodic[plane[0]], periodic[plane[1]] = inplane_periodic
    for seed in range(2):
        pos, r, box = _slab(seed, 700, thin, 1.1 * D, periodic, poly)
        _assert_equal_to_brute_force(pos, r, box, tuple(periodic))


@pytest.mark.parametrize("margin", [0.0, 3e-5])
def test_silo_like_slab_periodic_z(margin):
    # the benchmark geometry: thin along y, periodic along z, one layer along y
    pos, r, box = _slab(11, 900, 1, 1.1 * D, (False, False, True), poly=False)
    _assert_equal_to_brute_force(pos, r, box, (False, False, True), margin)


@pytest.mark.parametrize("depth", [2.15, 2.6, 3.5])
def test_periodic_thin_axis_minimum_image_per_pair(depth):
    # a periodic thin axis of one or two cells: one layer, minimum image per pair;
    # the particles spread over the whole depth, so pairs touch through the wrap
    pos, r, box = _slab(3, 700, 1, depth * D, (False, True, False), poly=True)
    rng = np.random.default_rng(4)
    pos[:, 1] = rng.uniform(-0.5, 1.5, pos.shape[0]) * depth * D
    got = _assert_equal_to_brute_force(pos, r, box, (False, True, False), min_pairs=100)
    # some contacts really are through the wrap along y
    dy = np.abs(np.mod(pos[got[1], 1], depth * D) - np.mod(pos[got[0], 1], depth * D))
    assert np.any(dy > 0.5 * depth * D)


def test_slab_thicker_than_two_cutoffs_two_layers_agrees():
    # 2.5 d deep with particles over the whole depth: floor(2.5 d / cut) = 2 layers
    pos, r, box = _slab(8, 800, 1, 2.5 * D, (False, False, True), poly=True)
    rng = np.random.default_rng(9)
    pos[:, 1] = rng.uniform(0.0, 2.5 * D, pos.shape[0])
    got = find_contacts(pos, r, box, (False, False, True))
    want = naive.contacts(pos, r, box, (False, False, True))
    assert len(want[0]) > 100
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])
    np.testing.assert_allclose(got[2], want[2], rtol=0, atol=1e-15)


def test_workspace_reused_across_quasi2d_and_3d_frames():
    # one workspace across frames whose grid switches between one and two layers
    ws = ContactWorkspace(views=True)
    for seed, depth in [(0, 1.1), (1, 2.5), (2, 1.1), (3, 3.0)]:
        pos, r, box = _slab(seed, 600, 1, depth * D, (False, False, True), poly=True)
        if depth > 2:
            pos[:, 1] = np.random.default_rng(seed).uniform(0.0, depth * D, pos.shape[0])
        got = find_contacts(pos, r, box, (False, False, True), workspace=ws)
        want = naive.contacts(pos, r, box, (False, False, True))
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])
        np.testing.assert_allclose(got[2], want[2], rtol=0, atol=1e-15)


def test_quasi2d_pair_buffer_overflow_grows_and_agrees():
    # margin 0.8 d: cut-off 1.8 d reaches the second neighbours, ~6 pairs per particle,
    # beyond the first pair buffer (4n + 16): the search counts, the buffer grows, again
    ws = ContactWorkspace()
    ws.buffers(600)
    first_cap = ws.pairs.shape[0] // 2  # the pair capacity of a first call
    pos, r, box = _slab(5, 600, 1, 1.1 * D, (False, False, True), poly=False)
    got = _assert_equal_to_brute_force(pos, r, box, (False, False, True), margin=0.8 * D,
                                       workspace=ws)
    assert len(got[0]) > first_cap
    assert ws.pairs.shape[0] // 2 >= len(got[0])


@pytest.mark.parametrize("inplane_periodic", [(False, False), (False, True)])
def test_quasi2d_rows_in_random_order(inplane_periodic):
    # rows in no spatial order: the pairs reach the sort far from their row order, and
    # each is insertion-sorted into its row's bucket (the slabs above are in lattice order)
    periodic = (inplane_periodic[0], False, inplane_periodic[1])
    pos, r, box = _slab(21, 800, 1, 1.1 * D, periodic, poly=True)
    perm = np.random.default_rng(4).permutation(pos.shape[0])
    got = _assert_equal_to_brute_force(pos[perm], r[perm], box, periodic)
    # every row's partners are strictly increasing: the (i, j) order of the keys
    assert np.all((got[0][1:] > got[0][:-1]) | ((got[0][1:] == got[0][:-1])
                                                & (got[1][1:] > got[1][:-1])))
