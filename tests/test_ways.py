"""The 12 connection ways against the geometry of docs/assemblies.md."""

import numpy as np
import pytest
from conftest import REF_NORMAL, ref_dmspt

from m2r_gym.robot import ways

D = 0.05


@pytest.mark.parametrize("way", range(12))
def test_dmspt_matches_matrix_exponential(way):
    for q in (-np.pi / 2, -0.3, 0.0, 0.7, np.pi / 2):
        np.testing.assert_allclose(ways.dmspt(way, q, D), ref_dmspt(way, q, D), atol=1e-13)


@pytest.mark.parametrize("way", range(12))
def test_mated_faces_are_flush_with_opposite_normals(way):
    """``T_ij(0)`` puts face C_k of ``j`` on ``i``'s C1, normals opposite (docs/assemblies.md)."""
    k, _ = ways.decode(way)
    T = ways.dmspt(way, 0.0, D)
    n_k = np.array(REF_NORMAL[k], float)
    face_centre_in_i = T[:3, :3] @ (D * n_k) + T[:3, 3]
    np.testing.assert_allclose(face_centre_in_i, [D, 0, 0], atol=1e-15)
    np.testing.assert_allclose(T[:3, :3] @ n_k, [-1, 0, 0], atol=1e-15)


def test_twelve_ways_give_twelve_distinct_poses():
    poses = [np.round(ways.mate_transform(w, D), 9) for w in range(12)]
    assert len({p.tobytes() for p in poses}) == 12


def test_encode_decode_round_trip_and_range():
    assert [ways.encode(*ways.decode(w)) for w in range(12)] == list(range(12))
    with pytest.raises(ValueError, match="outside 0..11"):
        ways.decode(12)
    with pytest.raises(ValueError):
        ways.encode(1, 0)
