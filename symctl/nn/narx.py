"""NARX neural-network predictor (thesis eq. 2.8-2.10, 2.25).

``y_hat(k+1) = f_NN(chi(k))`` with the regressor

    chi(k) = [u_1(k), ..., u_1(k - n_u), ..., u_n(k), ..., u_n(k - n_u),
              y_1(k), ..., y_1(k - n_y), ..., y_n(k), ..., y_n(k - n_y)]

(for the 2-DoF arm with n_u = n_y = 1 this is eq. 2.25's order) and a one-hidden-layer MLP
``f_NN = W2 sigmoid(W1 chi_n + b1) + b2`` (eq. 2.10, linear output), where the input and output
normalisation is part of the model: ``chi_n = (chi - x_mean) / x_std`` and
``y = y_mean + y_std * f``.  One network per output (the thesis's choice) or one multi-output
network: a :class:`NARXPredictor` holds the set and maps histories to the next output vector.

Weights are stored as ``.npz`` with explicit names and validated on load; never pickle.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from symctl.errors import FileFormatError, InputError, NonFiniteError, ShapeError
from symctl.validate import check_int, check_sampling_time

__all__ = ["MLP", "NARXPredictor", "FoldedNetwork", "regressor_size", "build_regressors", "regressor_indices"]

_KEYS = ("W1", "b1", "W2", "b2", "x_mean", "x_std", "y_mean", "y_std")


@dataclass(frozen=True)
class FoldedNetwork:
    """A predictor's networks as one: ``y = W2 sigmoid(W1 chi + b1) + b2`` on the raw regressor.

    The normalisations are folded into the weights and every network reads the whole regressor
    (zero weights on the entries it does not see), so a batched prediction is two matmuls; the
    compiled cost kernel and the exported controllers read these arrays."""

    W1: np.ndarray  #: (H, I) hidden weights of all networks stacked, input normalisation folded in
    b1: np.ndarray  #: (H,) hidden biases, the input mean folded in
    W2: np.ndarray  #: (n, H) output weights, each output's std folded in, zero off its network
    b2: np.ndarray  #: (n,) output biases, each output's mean folded in


def regressor_size(n: int, n_u: int, n_y: int) -> int:
    return n * (n_u + 1) + n * (n_y + 1)


def regressor_indices(n: int, n_u: int, n_y: int, joints) -> tuple:
    """Indices into the regressor (eq. 2.25 order) of the input and output lags of ``joints``:
    a network that sees only these joints (the thesis's SCARA: a q1 / q2 network on joints 1-2,
    a z network on joint 3)."""
    joints = sorted(int(j) for j in joints)
    if not joints or joints[0] < 0 or joints[-1] >= n:
        raise InputError("joints", joints, f"joint indices in [0, {n - 1}]")
    u = [j * (n_u + 1) + d for j in joints for d in range(n_u + 1)]
    y = [n * (n_u + 1) + j * (n_y + 1) + d for j in joints for d in range(n_y + 1)]
    return tuple(u + y)


def build_regressors(u: np.ndarray, y: np.ndarray, n_u: int, n_y: int):
    """(chi, y_next) of one run: u, y (K, n) -> chi (K', I), targets (K', n), K' = K - 1 - max(n_u, n_y)."""
    K, n = y.shape
    lag = max(n_u, n_y)
    ks = np.arange(lag, K - 1)
    cols = []
    for j in range(n):
        for d in range(n_u + 1):
            cols.append(u[ks - d, j])
    for j in range(n):
        for d in range(n_y + 1):
            cols.append(y[ks - d, j])
    return np.stack(cols, axis=1), y[ks + 1]


@dataclass
class MLP:
    """One-hidden-layer sigmoid MLP with linear output and built-in normalisation."""

    W1: np.ndarray  #: (H, I)
    b1: np.ndarray  #: (H,)
    W2: np.ndarray  #: (O, H)
    b2: np.ndarray  #: (O,)
    x_mean: np.ndarray  #: (I,)
    x_std: np.ndarray  #: (I,)
    y_mean: np.ndarray  #: (O,)
    y_std: np.ndarray  #: (O,)
    outputs: tuple = (0,)  #: indices of the plant outputs this network predicts
    meta: dict = field(default_factory=dict)
    #: indices of the regressor entries the network reads (None: all; see :func:`regressor_indices`)
    inputs: tuple | None = None

    def __post_init__(self):
        for k in _KEYS:
            setattr(self, k, np.asarray(getattr(self, k), dtype=float))
        H, I = self.W1.shape
        O = self.W2.shape[0]
        expect = {"b1": (H,), "W2": (O, H), "b2": (O,), "x_mean": (I,), "x_std": (I,), "y_mean": (O,), "y_std": (O,)}
        for k, shp in expect.items():
            if getattr(self, k).shape != shp:
                raise ShapeError(f"MLP.{k}", getattr(self, k).shape, f"{shp} (W1 is {self.W1.shape})")
        if len(self.outputs) != O:
            raise ShapeError("MLP.outputs", self.outputs, f"{O} output indices")
        for k in _KEYS:
            if not np.all(np.isfinite(getattr(self, k))):
                raise NonFiniteError(f"MLP.{k}", "NaN / inf values", "finite weights and normalisation constants")
        self._check_scales()
        self.outputs = tuple(int(o) for o in self.outputs)
        if self.inputs is not None:
            idx = np.asarray(self.inputs)
            if (idx.ndim != 1 or idx.dtype.kind not in "iu" or len(set(idx.tolist())) != idx.size
                    or np.any(idx < 0)):
                raise InputError("MLP.inputs", self.inputs, "distinct non-negative regressor indices")
            if idx.size != I:
                raise ShapeError("MLP.inputs", idx.size, f"{I} indices (W1 is {self.W1.shape})")
            self.inputs = tuple(int(i) for i in idx)

    def _check_scales(self):
        """Standard deviations must be normal positive floats and fold into finite weights: a zero
        or denormal std would make ``(chi - x_mean) / x_std`` (or ``W1 / x_std``) inf."""
        tiny = float(np.finfo(float).tiny)
        for key, weights in (("x_std", self.W1), ("y_std", self.W2.T)):
            std = getattr(self, key)
            if std.size and (np.any(std < tiny)):
                raise InputError(f"MLP.{key}", float(std.min()), f"standard deviations >= {tiny:.3g} (normal positive floats)")
            with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
                folded = weights / std if key == "x_std" else weights * std
            if not np.all(np.isfinite(folded)):
                raise InputError(f"MLP.{key}", float(std.min()), "scales for which the folded weights stay finite")

    @property
    def n_inputs(self) -> int:
        return self.W1.shape[1]

    @property
    def n_hidden(self) -> int:
        return self.W1.shape[0]

    def __call__(self, chi: np.ndarray) -> np.ndarray:
        """Numpy forward pass, chi (..., I) -> (..., O) (the ``inputs`` entries of a full regressor)."""
        chi = chi if self.inputs is None else chi[..., list(self.inputs)]
        xn = (chi - self.x_mean) / self.x_std
        h = 1.0 / (1.0 + np.exp(-(xn @ self.W1.T + self.b1)))
        return self.y_mean + self.y_std * (h @ self.W2.T + self.b2)

    def casadi(self, chi, guarded: bool = True):
        """Symbolic forward pass (SX or MX column chi of size I).

        ``guarded``: 1 / (1 + exp(-z)) differentiates to inf / inf = NaN once exp(-z) overflows (a
        saturated neuron, z < -709), which poisons IPOPT's gradient and Hessian; the guarded graph
        clips z to [-40, 40], which changes the value by < 4.3e-18 (exp(-40)) and keeps every
        derivative finite.  Derivative-free users (the compiled AOA) take ``guarded=False``: libm's
        fmin / fmax are calls, and the clip made the compiled solve 1.7x slower.
        """
        if self.inputs is not None:
            chi = ca.vertcat(*[chi[i] for i in self.inputs])
        xn = (chi - ca.DM(self.x_mean)) / ca.DM(self.x_std)
        z = ca.mtimes(ca.DM(self.W1), xn) + ca.DM(self.b1)
        if guarded:
            z = ca.fmin(ca.fmax(z, -40.0), 40.0)
        h = 1.0 / (1.0 + ca.exp(-z))
        return ca.DM(self.y_mean) + ca.DM(self.y_std) * (ca.mtimes(ca.DM(self.W2), h) + ca.DM(self.b2))

    def arrays(self, prefix="") -> dict:
        return {prefix + k: getattr(self, k) for k in _KEYS}


class NARXPredictor:
    """The set of networks that predicts the whole output vector y(k+1) of an n-output plant."""

    def __init__(self, nets: list[MLP], n: int, n_u: int, n_y: int, Ts: float, meta: dict | None = None):
        if not isinstance(nets, (list, tuple)) or not nets or not all(isinstance(net, MLP) for net in nets):
            shown = [type(net).__name__ for net in nets] if isinstance(nets, (list, tuple)) else type(nets).__name__
            raise InputError("nets", shown, "a non-empty list of MLP networks")
        self.nets = list(nets)
        self.n, self.n_u, self.n_y = check_int("n", n, 1), check_int("n_u", n_u, 0), check_int("n_y", n_y, 0)
        self.Ts = check_sampling_time(Ts)
        self.meta = dict(meta or {})
        I = regressor_size(self.n, self.n_u, self.n_y)
        covered = sorted(o for net in self.nets for o in net.outputs)
        if covered != list(range(self.n)):
            raise ShapeError("NARXPredictor outputs", covered, f"each of the {self.n} outputs exactly once")
        for k, net in enumerate(self.nets):
            if net.inputs is None and net.n_inputs != I:
                raise ShapeError(f"network {k} input size", net.n_inputs,
                                 f"{I} = n (n_u + 1) + n (n_y + 1) with n = {self.n}, n_u = {self.n_u}, n_y = {self.n_y}")
            if net.inputs is not None and max(net.inputs) >= I:
                raise ShapeError(f"network {k} inputs", list(net.inputs), f"regressor indices below {I}")
        # stacked form for fast batched evaluation: all nets share the regressor (a network that
        # reads a subset has zero weights on the other entries)
        blocks = []
        for net in self.nets:
            W = np.zeros((net.n_hidden, I))
            W[:, list(range(I)) if net.inputs is None else list(net.inputs)] = net.W1 / net.x_std
            blocks.append(W)
        H = np.cumsum([0] + [net.n_hidden for net in self.nets])
        W2, b2 = np.zeros((self.n, H[-1])), np.zeros(self.n)
        for k, net in enumerate(self.nets):
            for r, o in enumerate(net.outputs):
                W2[o, H[k]:H[k + 1]] = net.y_std[r] * net.W2[r]
                b2[o] = net.y_mean[r] + net.y_std[r] * net.b2[r]
        self.folded = FoldedNetwork(np.vstack(blocks),
                                    np.concatenate([net.b1 - (net.W1 / net.x_std) @ net.x_mean for net in self.nets]),
                                    W2, b2)

    @property
    def regressor_size(self) -> int:
        return regressor_size(self.n, self.n_u, self.n_y)

    # -- regressors ---------------------------------------------------------------------
    def regressor(self, u_hist, y_hist):
        """chi from histories u_hist (..., n, n_u+1), y_hist (..., n, n_y+1) (lag 0 first)."""
        return np.concatenate([np.reshape(u_hist, u_hist.shape[:-2] + (-1,)),
                               np.reshape(y_hist, y_hist.shape[:-2] + (-1,))], axis=-1)

    def predict(self, chi: np.ndarray) -> np.ndarray:
        """y(k+1) for regressors chi (..., I) (stacked networks, one matmul each layer)."""
        f = self.folded
        h = 1.0 / (1.0 + np.exp(-(chi @ f.W1.T + f.b1)))
        return h @ f.W2.T + f.b2

    def predict_nets(self, chi: np.ndarray) -> np.ndarray:
        """Same as :meth:`predict` through each network's own normalisation (reference path)."""
        out = np.zeros(chi.shape[:-1] + (self.n,))
        for net in self.nets:
            out[..., list(net.outputs)] = net(chi)
        return out

    def casadi_step(self, kind: str = "SX", guarded: bool = True) -> ca.Function:
        """CasADi ``step(chi) -> y_next``, the graph IPOPT differentiates (``guarded``: see
        :meth:`MLP.casadi`)."""
        S = ca.SX if kind == "SX" else ca.MX
        chi = S.sym("chi", self.regressor_size)
        y = S.zeros(self.n, 1)
        for net in self.nets:
            out = net.casadi(chi, guarded)
            for r, o in enumerate(net.outputs):
                y[o] = out[r]
        return ca.Function("narx_step", [chi], [y], ["chi"], ["y_next"])

    def rollout(self, u_hist, y_hist, u_future):
        """Recursive h-step prediction (predictions fed back), numpy, batched.

        u_hist (..., n, n_u+1) inputs up to k-1 (lag 0 = u(k-1)), y_hist (..., n, n_y+1) outputs
        up to k, u_future (..., h, n) = u(k), ..., u(k+h-1).  Returns y_hat(k+1..k+h) (..., h, n).
        """
        uh = np.array(u_hist, float)
        yh = np.array(y_hist, float)
        h = u_future.shape[-2]
        out = np.empty(u_future.shape[:-2] + (h, self.n))
        for i in range(h):
            uh = np.concatenate([u_future[..., i, :, None], uh[..., :-1]], axis=-1)
            y_next = self.predict(self.regressor(uh, yh))
            out[..., i, :] = y_next
            yh = np.concatenate([y_next[..., None], yh[..., :-1]], axis=-1)
        return out

    # -- persistence --------------------------------------------------------------------
    def save(self, path) -> Path:
        path = Path(path)
        arrays = {}
        for k, net in enumerate(self.nets):
            arrays.update(net.arrays(f"net{k}_"))
            arrays[f"net{k}_outputs"] = np.array(net.outputs, dtype=np.int64)
            if net.inputs is not None:
                arrays[f"net{k}_inputs"] = np.array(net.inputs, dtype=np.int64)
        meta = {"format": "symctl-narx-1", "n": self.n, "n_u": self.n_u, "n_y": self.n_y, "Ts": self.Ts,
                "n_nets": len(self.nets), "meta": self.meta, "net_meta": [net.meta for net in self.nets]}
        from symctl.fileio import save_npz_atomic

        return save_npz_atomic(path, False, **arrays, meta=np.array(json.dumps(meta)))

    @classmethod
    def load(cls, path) -> "NARXPredictor":
        """Read a predictor saved by :meth:`save`; any defect is a FileFormatError naming the file.

        NaN / inf weights or normalisation constants are refused (an MPC would apply junk torques).
        """
        from symctl.fileio import ArraySpec, meta_field, read_npz

        _, meta = read_npz(path, {}, what="symctl NARX weights file")
        if meta.get("format") != "symctl-narx-1":
            raise FileFormatError(path, f"meta 'format' = {meta.get('format')!r}, expected 'symctl-narx-1'")
        n_nets = meta_field(path, meta, "n_nets", "pos_int")
        net_meta = meta_field(path, meta, "net_meta", "list")
        if len(net_meta) != n_nets or not all(isinstance(m, dict) for m in net_meta):
            raise FileFormatError(path, f"meta 'net_meta' has {len(net_meta)} entries, expected {n_nets} JSON objects")
        n, n_u, n_y = (meta_field(path, meta, k, kind) for k, kind in (("n", "pos_int"), ("n_u", "nonneg_int"),
                                                                        ("n_y", "nonneg_int")))
        Ts = meta_field(path, meta, "Ts", "pos_float")
        ranks = {"W1": 2, "b1": 1, "W2": 2, "b2": 1, "x_mean": 1, "x_std": 1, "y_mean": 1, "y_std": 1}
        spec = {f"net{k}_{key}": ArraySpec(ranks[key]) for k in range(n_nets) for key in _KEYS}
        spec.update({f"net{k}_outputs": ArraySpec(1, integer=True) for k in range(n_nets)})
        optional = {f"net{k}_inputs": ArraySpec(1, integer=True) for k in range(n_nets)}
        arrays, _ = read_npz(path, spec, optional, what="symctl NARX weights file")
        try:
            nets = [MLP(**{key: arrays[f"net{k}_{key}"] for key in _KEYS},
                        outputs=tuple(arrays[f"net{k}_outputs"].tolist()), meta=net_meta[k],
                        inputs=tuple(arrays[f"net{k}_inputs"].tolist()) if f"net{k}_inputs" in arrays else None)
                    for k in range(n_nets)]
            return cls(nets, n, n_u, n_y, Ts, meta.get("meta"))
        except InputError as exc:  # shapes that do not fit together, non-positive scales, ...
            raise FileFormatError(path, str(exc)) from None
