import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial import cKDTree

from rio3d.geometry.nearest import NearestTree


@pytest.fixture
def clouds():
    rng = np.random.default_rng(3)
    return rng.random((5000, 3)), rng.random((2000, 3)) * 1.4 - 0.2


@pytest.mark.parametrize("k", [1, 4])
@pytest.mark.parametrize("bound", [np.inf, 0.03])
def test_matches_scipy(clouds, k, bound):
    pts, q = clouds
    d0, j0 = cKDTree(pts).query(q, k=k, distance_upper_bound=bound)
    d1, j1 = NearestTree(pts).query(q, k=k, distance_upper_bound=bound)
    assert d1.shape == d0.shape and j1.shape == j0.shape and j1.dtype == np.int64
    np.testing.assert_allclose(d1, d0, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(j1, j0)  # random points: no ties
    if np.isfinite(bound):
        missing = ~np.isfinite(d1)
        assert missing.any() and np.all(j1[missing] == len(pts))


def test_empty_query_and_bad_input(clouds):
    pts, _ = clouds
    tree = NearestTree(pts)
    d, j = tree.query(np.zeros((0, 3)))
    assert d.shape == (0,) and j.shape == (0,)
    d, j = tree.query(np.zeros((0, 3)), k=3)
    assert d.shape == (0, 3)
    with pytest.raises(ValueError, match="k must be"):
        tree.query(pts[:2], k=0)
    with pytest.raises(ValueError, match="at least one point"):
        NearestTree(np.zeros((0, 3)))


def test_same_answer_for_any_thread_count(tmp_path):
    """A query spread over the pipeline's threads in parts (``tree_query``) gives the
    answer of one call on one thread."""
    rng = np.random.default_rng(4)
    np.save(tmp_path / "p.npy", rng.random((5000, 3)))
    np.save(tmp_path / "q.npy", rng.random((20000, 3)))
    script = ("import sys, numpy as np; from rio3d.geometry.nearest import NearestTree; "
              "from rio3d.utils.threads import tree_query; "
              "d, j = tree_query(NearestTree(np.load(sys.argv[1])), np.load(sys.argv[2]), "
              "k=2, distance_upper_bound=0.05); np.save(sys.argv[3], np.c_[d, j])")
    outs = []
    for n in (1, 2):
        out = tmp_path / f"out{n}.npy"
        env = dict(os.environ, OMP_NUM_THREADS=str(n))
        subprocess.run([sys.executable, "-c", script, str(tmp_path / "p.npy"),
                        str(tmp_path / "q.npy"), str(out)], check=True, env=env)
        outs.append(np.load(out))
    np.testing.assert_array_equal(outs[0], outs[1])


def test_pykdtree_answers_on_the_calling_thread_alone():
    """pykdtree's OpenMP runtime starts with one thread (a fresh interpreter with
    ``OMP_NUM_THREADS`` unset: it would take every core), and the variable is left as it
    was."""
    script = ("import os, numpy as np; from rio3d.geometry.nearest import NearestTree; "
              "NearestTree(np.zeros((3, 3))).query(np.zeros((1, 3))); "
              "from threadpoolctl import threadpool_info; "
              "n = [i['num_threads'] for i in threadpool_info() "
              "if 'pykdtree' in i['filepath']]; "
              "print(n, os.environ.get('OMP_NUM_THREADS'))")
    env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"}
    out = subprocess.run([sys.executable, "-c", script], check=True, env=env,
                         capture_output=True, text=True).stdout.strip()
    assert out == "[1] None"
