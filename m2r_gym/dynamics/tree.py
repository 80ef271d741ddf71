"""A generic rigid-body tree and its equations of motion (the model; the kernels do the math).

A tree has links ``0..nl-1`` numbered parents first. Link ``i > 0`` hangs from ``parent[i]`` through one
1-DOF joint: ``T_λ(i),i(q_i) = M_i · exp([A_i] q_i)`` with home transform ``M_i`` and screw ``A_i`` in
the link frame. Link 0 is the root: welded to the world at ``M_0``, or carrying a free joint with MuJoCo's
coordinates (``qpos = (p, quat)``, ``qvel = (ṗ_world, ω_body)``), which gives the full ``(6 + n)`` system.
Named frames are fixed to links (module blocks, connectors, an end effector).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from m2r_gym.dynamics import kernels as K
from m2r_gym.dynamics import layout, recursions
from m2r_gym.robot.lie import adjoint, inv_T, skew

GRAVITY = np.array([0.0, 0.0, -9.81])


class DynamicsData:
    """Reusable workspace for one tree (Pinocchio's *data*): the results of the last call live here.

    Pass one to the tree's methods (``data=``) to avoid copies in a control loop; the returned arrays are
    then views into it, overwritten by the next call. Without one, a method works in the tree's own
    workspace and returns fresh copies.
    """

    __slots__ = ("C", "G", "M", "_n_links", "buffer", "out", "tau", "ws")

    def __init__(self, n_links: int, nv: int) -> None:
        self._n_links = n_links
        self.buffer = np.zeros(layout.data_size(n_links, nv))  # M | C | G | τ | workspace (see layout.py)
        m = nv * nv
        self.out = self.buffer[: 2 * m + nv]
        self.M = self.out[:m].reshape(nv, nv)
        self.C = self.out[m : 2 * m].reshape(nv, nv)
        self.G = self.out[2 * m :]
        self.tau = self.buffer[2 * m + nv : 2 * m + 2 * nv]
        self.ws = self.buffer[2 * m + 2 * nv :]

    def __reduce__(self):  # the result arrays are views into ``buffer``: rebuild rather than copy them apart
        return (DynamicsData, (self._n_links, self.tau.shape[0]))


def _check_inertia(G: np.ndarray) -> None:
    """Each of the stacked ``G`` must be a rigid-body spatial inertia ``[[J, [h]], [−[h], m 1]]``, ``m > 0``."""
    m = G[:, 3, 3]
    bad_mass = (m < 0.0) | ((m == 0.0) & np.any(G.reshape(len(G), -1) != 0.0, axis=1))
    if bad_mass.any():
        i = int(np.argmax(bad_mass))
        raise ValueError(f"inertia[{i}]: mass must be positive, got {m[i]}")
    bad = (np.abs(G[:, 3:, 3:] - m[:, None, None] * np.eye(3)).max(axis=(1, 2)) > 1e-12) | (
        np.abs(G - np.swapaxes(G, 1, 2)).max(axis=(1, 2)) > 1e-12
    )
    if bad.any():
        raise ValueError(
            f"inertia[{int(np.argmax(bad))}]: not a rigid-body spatial inertia (expected [[J, [h]], [-[h], m 1]])"
        )


def _mass_moment_inertia(G: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(m, h = m·com, J)`` of stacked spatial inertias ``[[J, [h]], [−[h], m 1]]`` (``J`` about the frame origin)."""
    H = G[:, :3, 3:]
    return G[:, 3, 3], np.stack([H[:, 2, 1], H[:, 0, 2], H[:, 1, 0]], axis=1), G[:, :3, :3]


def _joint_frames(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frames ``N_i`` (poses in the link frames) on the axes of screws ``A_i`` (rows), z along them, with
    ``A_i = Ad_{N_i} (0, 0, w_i, 0, 0, u_i)``.

    Revolute or helical (``ω ≠ 0``): origin ``ω × v / |ω|²``, ``w = |ω|``, ``u = ω·v / |ω|``;
    prismatic: z along ``v``, ``w = 0``, ``u = |v|``; no motion: ``N = 1``, ``w = u = 0``.
    """
    omega, v = A[:, :3], A[:, 3:]
    s, n = np.linalg.norm(omega, axis=1), np.linalg.norm(v, axis=1)
    rev, pri = s > 0.0, (s == 0.0) & (n > 0.0)
    s_, n_ = np.where(rev, s, 1.0)[:, None], np.where(pri, n, 1.0)[:, None]
    z = np.where(rev[:, None], omega / s_, np.where(pri[:, None], v / n_, [0.0, 0.0, 1.0]))
    origin = np.where(rev[:, None], (skew(omega) @ v[:, :, None])[:, :, 0] / s_**2, 0.0)
    x = (skew(z) @ np.eye(3)[np.argmin(np.abs(z), axis=1)][:, :, None])[:, :, 0]
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    N = np.zeros((A.shape[0], 4, 4))
    N[:, :3, 0], N[:, :3, 1], N[:, :3, 2], N[:, :3, 3], N[:, 3, 3] = x, (skew(z) @ x[:, :, None])[:, :, 0], z, origin, 1
    u = np.where(rev, np.einsum("ij,ij->i", omega, v) / s_[:, 0], np.where(pri, n, 0.0))
    return N, s, u


_F64 = np.dtype(np.float64)


def _as_vector(x: object, name: str) -> np.ndarray:
    """``x`` as a C-contiguous, writeable 1-D float64 array (shapes and finiteness are checked by the kernels)."""
    if type(x) is np.ndarray and x.dtype is _F64 and x.ndim == 1 and x.flags.c_contiguous and x.flags.writeable:
        return x
    try:
        x = np.array(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a 1-D float array, got {type(x).__name__}") from None
    if x.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D array, got shape {x.shape}")
    return x


@dataclass(frozen=True, eq=False)
class RigidBodyTree:
    """Immutable description of a tree of rigid links (Pinocchio's *model*; the workspace is a :class:`DynamicsData`).

    Attributes:
        parent: ``(nl,)`` parent link of each link, ``-1`` for the root, ``parent[i] < i``.
        home: ``(nl, 4, 4)`` home transform ``M_i`` in the parent link's frame (root: pose in the world).
        screw: ``(nl, 6)`` joint screw ``A_i = (ω, v)`` in link ``i``'s frame (root: unused).
        inertia: ``(nl, 6, 6)`` spatial inertia ``𝒢_i`` in link ``i``'s frame.
        armature: ``(nv,)`` rotor inertia added to the diagonal of ``M`` (MuJoCo's ``armature``).
        floating: the root carries a free joint (6 extra DOF before the joints).
        gravity_vector: gravitational acceleration in the world, default ``(0, 0, −9.81)``.
        frames: named frames ``name → (link, 4×4 pose in the link frame)``.
    """

    parent: np.ndarray
    home: np.ndarray
    screw: np.ndarray
    inertia: np.ndarray
    armature: np.ndarray
    floating: bool = False
    gravity_vector: np.ndarray = field(default_factory=lambda: GRAVITY.copy())
    frames: Mapping[str, tuple[int, np.ndarray]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        parent = np.ascontiguousarray(self.parent, dtype=np.int64)
        nl = parent.shape[0]
        if nl < 1 or parent[0] != -1 or np.any(parent[1:] < 0) or np.any(parent[1:] >= np.arange(1, nl)):
            raise ValueError("parent: expected parent[0] = -1 and 0 <= parent[i] < i (links numbered parents first)")
        arrays = {
            "home": (self.home, (nl, 4, 4)),
            "screw": (self.screw, (nl, 6)),
            "inertia": (self.inertia, (nl, 6, 6)),
            "armature": (self.armature, (self.nv_of(nl, self.floating),)),
            "gravity_vector": (self.gravity_vector, (3,)),
        }
        object.__setattr__(self, "parent", parent)
        parent.flags.writeable = False
        for name, (value, shape) in arrays.items():
            arr = np.ascontiguousarray(value, dtype=np.float64)
            if arr.shape != shape or not np.isfinite(arr).all():
                raise ValueError(f"{name}: expected finite values of shape {shape}, got {arr.shape}")
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        # the kernels' flat layout (see layout.py): one model buffer, links then topo
        nroot = 6 if self.floating else 0
        model = np.zeros(nl * (layout.LINK_SIZE + 3))
        links = model[: nl * layout.LINK_SIZE].reshape(nl, layout.LINK_SIZE)
        topo = model[nl * layout.LINK_SIZE :].view(np.int64).reshape(3, nl)
        topo[0] = parent
        topo[1] = np.concatenate([[0], nroot + np.arange(nl - 1)])
        topo[2] = np.concatenate([[nroot], nroot + np.arange(1, nl)])
        # joint-aligned link frames N_i: T_λ,i(q) = M_i exp([A_i] q) = N_λ C_i Z(q) N_i⁻¹, C_i = N_λ⁻¹ M_i N_i
        _check_inertia(self.inertia)
        N, w, u = np.tile(np.eye(4), (nl, 1, 1)), np.zeros(nl), np.zeros(nl)
        if nl > 1:
            N[1:], w[1:], u[1:] = _joint_frames(self.screw[1:])
        C = inv_T(N[parent]) @ self.home @ N
        C[0] = self.home[0]
        Ad = adjoint(N)
        m, h, J = _mass_moment_inertia(np.swapaxes(Ad, 1, 2) @ self.inertia @ Ad)
        links[:, layout.ROT : layout.POS], links[:, layout.POS : layout.JOINT] = (
            C[:, :3, :3].reshape(nl, 9),
            C[:, :3, 3],
        )
        links[:, layout.JOINT], links[:, layout.JOINT + 1] = w, u
        (
            links[:, layout.MASS],
            links[:, layout.MASS + 1 : layout.MASS + 4],
            links[:, layout.MASS + 4 : layout.ARMATURE],
        ) = m, h, J.reshape(nl, 9)
        links[1:, layout.ARMATURE] = self.armature[nroot:]
        links[0, layout.ARMATURE : layout.ARMATURE + nroot] = self.armature[:nroot]
        links[0, layout.GRAVITY : layout.LINK_SIZE] = self.gravity_vector
        object.__setattr__(self, "_kernel_model", (topo, links))  # views of ``_model`` for compiled callers
        object.__setattr__(self, "_model", model)
        object.__setattr__(self, "_from_joint_frames", inv_T(N))  # link frame i in N_i
        names = list(self.frames)
        if names:  # named frames in the joint-aligned link frames, in one batched product
            idx = np.array([self.frames[k][0] for k in names])
            T = self._from_joint_frames[idx] @ np.stack([self.frames[k][1] for k in names])
            offsets = {k: (int(i), T[j]) for j, (k, i) in enumerate(zip(names, idx, strict=True))}
        else:
            offsets = {}
        object.__setattr__(self, "_joint_frame_offsets", offsets)
        object.__setattr__(self, "_data", DynamicsData(self.n_links, self.nv))
        object.__setattr__(self, "_zeros", np.zeros(self.nv))

    @staticmethod
    def nv_of(n_links: int, floating: bool) -> int:
        """Velocity coordinates of a tree of ``n_links`` links."""
        return n_links - 1 + (6 if floating else 0)

    @property
    def n_links(self) -> int:
        return self.parent.shape[0]

    @property
    def n_joints(self) -> int:
        """Number of joints (the coordinates after a floating root's six)."""
        return self.n_links - 1

    @property
    def nv(self) -> int:
        """Number of velocity coordinates (``6 + n_joints`` for a floating root)."""
        return self.nv_of(self.n_links, self.floating)

    @property
    def nq(self) -> int:
        """Number of position coordinates (``7 + n_joints`` for a floating root: position and quaternion)."""
        return self.nv + (1 if self.floating else 0)

    @property
    def kernel_model(self) -> tuple[np.ndarray, np.ndarray]:
        """``(topo, links)``: the tree as the compiled kernels read it (``m2r_gym.dynamics.recursions``)."""
        return self._kernel_model

    @property
    def model_buffer(self) -> np.ndarray:
        """The one flat array that ``topo`` and ``links`` are views of (the ``*_into`` entry points take it)."""
        return self._model

    def create_data(self) -> DynamicsData:
        """A new workspace for this tree."""
        return DynamicsData(self.n_links, self.nv)

    @classmethod
    def from_space_screws(
        cls,
        M_list: Sequence[np.ndarray],
        S_list: np.ndarray,
        G_list: Sequence[np.ndarray],
        gravity: Sequence[float] = GRAVITY,
    ) -> RigidBodyTree:
        """An open chain in Modern Robotics' form (MR §8.3): ``M_{i-1,i}``, space screws ``S_i`` (columns), ``𝒢_i``.

        Frame ``{n+1}`` of ``M_list`` (when given) becomes the frame ``"ee"``.
        """
        S_list = np.asarray(S_list, float)
        n = S_list.shape[1]
        home = [np.eye(4)] + [np.asarray(M, float) for M in M_list[:n]]
        M0i = np.eye(4)
        screw = [np.zeros(6)]
        for i in range(n):
            M0i = M0i @ home[i + 1]
            screw.append(adjoint(inv_T(M0i)) @ S_list[:, i])  # A_i = Ad_{M_{0,i}^-1} S_i
        frames = {"ee": (n, np.asarray(M_list[n], float))} if len(M_list) > n else {}
        return cls(
            parent=np.arange(-1, n),
            home=np.stack(home),
            screw=np.stack(screw),
            inertia=np.stack([np.zeros((6, 6)), *[np.asarray(G, float) for G in G_list]]),
            armature=np.zeros(n),
            gravity_vector=np.asarray(gravity, float),
            frames=frames,
        )

    # ---------------------------------------------------------------- equations of motion
    # Each method calls its typed entry point straight away (``*_into``: the term alone, compiled for exactly
    # C-contiguous float64 vectors) and takes the slow path, :meth:`_call`, only when the kernel refuses the
    # inputs (TypeError: not such vectors; AttributeError: no DynamicsData) or returns a non-zero status.
    # The four lines of that fast path are written out in each method: a shared helper costs one more
    # Python call, ≈ 0.1 µs, a seventh of a mass_matrix call at 6 modules.
    def _call(self, kernel, data: DynamicsData | None, **vectors: object) -> DynamicsData:
        """``kernel(model, *vectors, data.buffer)`` on inputs converted to float64 vectors and checked; a clear
        ``ValueError`` for a wrong shape, a non-finite entry or a workspace that is not this tree's."""
        d = self._data if data is None else data
        if not isinstance(d, DynamicsData):
            raise ValueError(f"data: expected a DynamicsData from create_data(), got {type(d).__name__}")
        arrays = {name: _as_vector(x, name) for name, x in vectors.items()}
        status = kernel(self._model, *arrays.values(), d.buffer)
        if status == layout.BAD_DATA:
            raise ValueError("data: this workspace belongs to another tree (use this tree's create_data())")
        if status:
            self._raise(status, **arrays)
        return d

    def _raise(self, status: int, **vectors: np.ndarray) -> None:
        sizes = {"q": self.nq, "tau": self.nv}
        for name, x in vectors.items():
            n = sizes.get(name, self.nv)
            if x.shape != (n,):
                raise ValueError(f"{name}: expected shape ({n},), got {x.shape}")
            if not np.isfinite(x).all():
                raise ValueError(f"{name}: expected finite values of shape ({n},), got NaN or inf")
        raise AssertionError(f"kernel status {status}")  # unreachable: the kernel checks only the above

    def mass_matrix(self, q: np.ndarray, data: DynamicsData | None = None) -> np.ndarray:
        """``M(q)``, ``(nv, nv)``, armature on the diagonal."""
        d = self._data if data is None else data
        try:
            if K.mass_matrix_into(self._model, q, d.buffer) == layout.OK:
                return d.M if data is not None else d.M.copy()
        except (TypeError, AttributeError):
            pass
        d = self._call(K.mass_matrix_into, data, q=q)
        return d.M if data is not None else d.M.copy()

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray, data: DynamicsData | None = None) -> np.ndarray:
        """``C(q, q̇)`` with ``Ṁ − 2C`` skew-symmetric (Christoffel-consistent)."""
        d = self._data if data is None else data
        try:
            if K.coriolis_matrix_into(self._model, q, qd, d.buffer) == layout.OK:
                return d.C if data is not None else d.C.copy()
        except (TypeError, AttributeError):
            pass
        d = self._call(K.coriolis_matrix_into, data, q=q, qd=qd)
        return d.C if data is not None else d.C.copy()

    def gravity(self, q: np.ndarray, data: DynamicsData | None = None) -> np.ndarray:
        """``G(q)``, the generalised gravity force."""
        d = self._data if data is None else data
        try:
            if K.gravity_into(self._model, q, d.buffer) == layout.OK:
                return d.G if data is not None else d.G.copy()
        except (TypeError, AttributeError):
            pass
        d = self._call(K.gravity_into, data, q=q)
        return d.G if data is not None else d.G.copy()

    def terms(
        self, q: np.ndarray, qd: np.ndarray, data: DynamicsData | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M, C, G)`` in one pass over the tree (what controllers call at every step)."""
        d = self._data if data is None else data
        try:
            if K.terms_into(self._model, q, qd, d.buffer) == layout.OK:
                return (d.M, d.C, d.G) if data is not None else (d.M.copy(), d.C.copy(), d.G.copy())
        except (TypeError, AttributeError):
            pass
        d = self._call(K.terms_into, data, q=q, qd=qd)
        return (d.M, d.C, d.G) if data is not None else (d.M.copy(), d.C.copy(), d.G.copy())

    def inverse_dynamics(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, data: DynamicsData | None = None
    ) -> np.ndarray:
        """``τ = M q̈ + C q̇ + G`` by recursive Newton–Euler."""
        d = self._data if data is None else data
        try:
            if K.rnea_into(self._model, q, qd, qdd, d.buffer) == layout.OK:
                return d.tau if data is not None else d.tau.copy()
        except (TypeError, AttributeError):
            pass
        d = self._call(K.rnea_into, data, q=q, qd=qd, qdd=qdd)
        return d.tau if data is not None else d.tau.copy()

    def passivity_torque(
        self, q: np.ndarray, qd: np.ndarray, qd_r: np.ndarray, qdd_r: np.ndarray, data: DynamicsData | None = None
    ) -> np.ndarray:
        """``τ = M(q) q̈_r + C(q, q̇) q̇_r + G(q)``: the model term of Slotine–Li (passivity-based) controllers.

        O(n) Newton–Euler (:func:`~m2r_gym.dynamics.recursions.passivity_torque`), with the same
        Christoffel-consistent ``C`` as :meth:`coriolis_matrix`, without forming ``M`` or ``C``.
        """
        d = self._data if data is None else data
        try:
            if K.passivity_torque_into(self._model, q, qd, qd_r, qdd_r, d.buffer) == layout.OK:
                return d.tau if data is not None else d.tau.copy()
        except (TypeError, AttributeError):
            pass
        d = self._call(K.passivity_torque_into, data, q=q, qd=qd, qd_r=qd_r, qdd_r=qdd_r)
        return d.tau if data is not None else d.tau.copy()

    # ---------------------------------------------------------------- batches of states
    def _batch(self, arrays: dict[str, object]) -> list[np.ndarray]:
        """The named ``(B, n)`` arrays as C-contiguous float64, checked: shapes (``q``: ``nq`` columns, the rest
        ``nv``), one ``B`` for all, finite values."""
        out, rows = [], None
        for name, x in arrays.items():
            try:
                x = np.ascontiguousarray(x, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"{name}: expected a (B, n) float array, got {type(x).__name__}") from None
            n = self.nq if name == "q" else self.nv
            if x.ndim != 2 or x.shape[1] != n or (rows is not None and x.shape[0] != rows):
                raise ValueError(f"{name}: expected shape ({rows if rows is not None else 'B'}, {n}), got {x.shape}")
            if not np.isfinite(x).all():
                raise ValueError(f"{name}: expected finite values, got NaN or inf")
            rows = x.shape[0]
            out.append(x)
        return out

    # ``threads``: how many chunks of rows the batch is split into, run in numba's threads (at most
    # ``numba.get_num_threads()`` at once). 1, the default, runs it in the calling thread: on a machine whose
    # cores are busy with other work, a parallel batch waits for its slowest thread, up to a scheduler time
    # slice (milliseconds, against ≈ 1 µs a state).
    def terms_batch(self, q: np.ndarray, qd: np.ndarray, threads: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`terms` of ``B`` states in one compiled loop: ``q`` ``(B, nq)``, ``qd`` ``(B, nv)`` →
        ``M, C`` ``(B, nv, nv)`` and ``G`` ``(B, nv)``, new arrays; ``threads`` shares the batch between threads."""
        q, qd = self._batch({"q": q, "qd": qd})
        b, nv = q.shape[0], self.nv
        M, C, G = np.empty((b, nv, nv)), np.empty((b, nv, nv)), np.empty((b, nv))
        self._check_status(K.terms_batch_into(self._model, q, qd, M, C, G, self._batch_data(b, threads)))
        return M, C, G

    def inverse_dynamics_batch(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, threads: int = 1) -> np.ndarray:
        """:meth:`inverse_dynamics` of ``B`` states: ``(B, nq)``, ``(B, nv)``, ``(B, nv)`` → ``τ`` ``(B, nv)``
        (``threads`` as :meth:`terms_batch`)."""
        q, qd, qdd = self._batch({"q": q, "qd": qd, "qdd": qdd})
        tau = np.empty((q.shape[0], self.nv))
        self._check_status(K.rnea_batch_into(self._model, q, qd, qdd, tau, self._batch_data(q.shape[0], threads)))
        return tau

    def passivity_torque_batch(
        self, q: np.ndarray, qd: np.ndarray, qd_r: np.ndarray, qdd_r: np.ndarray, threads: int = 1
    ) -> np.ndarray:
        """:meth:`passivity_torque` of ``B`` states → ``τ`` ``(B, nv)`` (``threads`` as :meth:`terms_batch`)."""
        q, qd, qd_r, qdd_r = self._batch({"q": q, "qd": qd, "qd_r": qd_r, "qdd_r": qdd_r})
        tau = np.empty((q.shape[0], self.nv))
        data = self._batch_data(q.shape[0], threads)
        self._check_status(K.passivity_torque_batch_into(self._model, q, qd, qd_r, qdd_r, tau, data))
        return tau

    def _batch_data(self, rows: int, threads: object) -> np.ndarray:
        """One workspace per chunk of a batch of ``rows``: ``threads`` chunks (fewer for fewer rows)."""
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
            raise ValueError(f"threads: expected an integer >= 1, got {threads!r}")
        return np.zeros((max(1, min(threads, rows)), layout.data_size(self.n_links, self.nv)))

    @staticmethod
    def _check_status(status: int) -> None:
        if status:  # the inputs were checked: a kernel status here is a bug
            raise AssertionError(f"kernel status {status}")

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``q̈ = M⁻¹ (τ − C q̇ − G)`` (Cholesky solve)."""
        tau = _as_vector(tau, "tau")
        if tau.shape != (self.nv,) or not np.isfinite(tau).all():
            self._raise(layout.BAD_SHAPE, tau=tau)
        bias = self.inverse_dynamics(q, qd, self._zeros)
        L = np.linalg.cholesky(self.mass_matrix(q))
        return np.linalg.solve(L.T, np.linalg.solve(L, tau - bias))

    # ---------------------------------------------------------------- kinematics
    def _joint_frame_poses(self, q: np.ndarray) -> np.ndarray:
        q = _as_vector(q, "q")
        status = layout.check_q(self._kernel_model[0], q)
        if status != layout.OK:
            self._raise(status, q=q)
        T = np.empty((self.n_links, 4, 4))
        recursions.link_poses(self._kernel_model[0], self._kernel_model[1], q, T)
        return T

    def link_poses(self, q: np.ndarray) -> np.ndarray:
        """World pose of every link, ``(nl, 4, 4)``."""
        return self._joint_frame_poses(q) @ self._from_joint_frames

    def frame_pose(self, q: np.ndarray, frame: str) -> np.ndarray:
        """World pose of a named frame."""
        link, offset = self._frame(frame)
        return self._joint_frame_poses(q)[link] @ offset

    def jacobian(self, q: np.ndarray, frame: str, kind: str = "space") -> np.ndarray:
        """``6 × nv`` Jacobian of a named frame: ``"space"`` (``V_s = J_s q̇``) or ``"body"`` (``V_b = J_b q̇``)."""
        if kind not in ("space", "body"):
            raise ValueError(f"kind: expected 'space' or 'body', got {kind!r}")
        link, offset = self._frame(frame)
        q = _as_vector(q, "q")
        J, T = np.empty((6, self.nv)), np.empty((4, 4))
        status = recursions.space_jacobian(self._kernel_model[0], self._kernel_model[1], q, link, J, T)
        if status != layout.OK:
            self._raise(status, q=q)
        return adjoint(inv_T(T @ offset)) @ J if kind == "body" else J

    def _frame(self, frame: str) -> tuple[int, np.ndarray]:
        """The frame's link and its pose in that link's joint-aligned frame (the kernels' link frame)."""
        if frame not in self.frames:
            names = ", ".join(list(self.frames)[:6])
            raise ValueError(f"frame: unknown frame {frame!r} (e.g. {names}, ...)")
        return self._joint_frame_offsets[frame]
