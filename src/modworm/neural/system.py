"""The nervous system: leak, gap junctions and graded synapses composed (docs/equations.md §2)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from modworm._errors import ModwormError, UnknownNameError, name_hint
from modworm.neural._abstract import AbstractLinearCurrent, AbstractSynapse
from modworm.neural.channels._base import Membrane
from modworm.neural.gap_junction import GapJunctions
from modworm.neural.leak import LeakCurrent
from modworm.neural.parameters import BASE_PARAMETERS, NeuralParameters
from modworm.neural.synapse import GradedSynapses

__all__ = ["ChannelGroup", "NervousSystem"]


class Annotation(dict):
    """Descriptive metadata carried by a module without affecting compilation.

    It is a static pytree field, but all annotations compare equal and hash alike, so
    two systems that differ only in their description (e.g. which neurons were ablated)
    share one compiled program and can be stacked for ``vmap``.
    """

    def __eq__(self, other):
        return isinstance(other, Annotation)

    def __ne__(self, other):
        return not self.__eq__(other)

    def __hash__(self):
        return hash(Annotation)


def _normalise(name: str) -> str:
    from modworm.anatomy import canonical_name

    return canonical_name(name)


class ChannelGroup(eqx.Module):
    """A :class:`~modworm.neural.channels.Membrane` and the neurons (indices) it models."""

    membrane: Membrane
    index: tuple[int, ...] = eqx.field(static=True)

    @property
    def idx(self) -> np.ndarray:
        return np.asarray(self.index, dtype=int)


class NervousSystem(eqx.Module):
    r"""A nervous system assembled from modules (docs/equations.md §2, Eq. 1).

    .. math::
        C \dot V_i = -\Big[\sum_{m} I^{m}_i(V) + I^{syn}_i(V, s)\Big] + I^{ext}_i(t)

    where the ``currents`` are linear membrane currents (leak, gap junctions, …) and
    ``synapse`` the chemical-synapse module with its activity ``s``. Any module can be
    replaced by another implementing the same interface (``eqx.tree_at`` or
    :meth:`replace`), without touching the others.

    Attributes
    ----------
    neurons:
        Neuron names, in the order of every array.
    capacitance_nF:
        Membrane capacitance C per neuron.
    currents:
        The linear currents (base model: :class:`LeakCurrent`, :class:`GapJunctions`).
    synapse:
        The synapse module (base model: :class:`GradedSynapses`).
    config:
        A JSON-serialisable description of how the system was built (connectome,
        parameters, ablations), stored in result files. It is an :class:`Annotation`:
        it never causes recompilation and does not prevent stacking systems for vmap.
    channels:
        Neurons with non-linear channels (docs/channels.md): one :class:`ChannelGroup` per
        membrane model and its neurons; empty in the base model. Add them with
        :meth:`with_channels`.
    """

    neurons: tuple[str, ...] = eqx.field(static=True)
    capacitance_nF: Float[Array, " n"]
    currents: tuple[AbstractLinearCurrent, ...]
    synapse: AbstractSynapse
    config: Annotation = eqx.field(static=True, default_factory=Annotation, converter=Annotation)
    channels: tuple[ChannelGroup, ...] = ()

    def __check_init__(self):
        n = len(self.neurons)
        if jnp.shape(self.capacitance_nF) != (n,):
            raise ModwormError(
                f"NervousSystem.capacitance_nF must have shape ({n},) (one per neuron); got "
                f"{jnp.shape(self.capacitance_nF)}."
            )

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_connectome(
        cls,
        connectome: Any,
        params: NeuralParameters = BASE_PARAMETERS,
        *,
        ablate: Iterable[str] = (),
        polarity: Float[Array, "n n"] | np.ndarray | None = None,
    ) -> NervousSystem:
        """Build the base model from a connectome.

        Parameters
        ----------
        connectome:
            A :class:`modworm.data.Connectome` (or anything with ``neurons``, ``gap``,
            ``syn`` (row = presynaptic), ``inhibitory``).
        params:
            Scalar parameters (default: the base model).
        ablate:
            Neurons whose every gap junction and synapse is removed.
        polarity:
            Optional per-connection reversal potentials ``E[post, pre]`` (mV), replacing the
            presynaptic-type default (E_inh for inhibitory presynaptic neurons, else E_exc).
        """
        from modworm._jax import ensure_x64

        ensure_x64()  # the parameters are float64 arrays even in a fresh process
        neurons = tuple(connectome.neurons)
        n = len(neurons)
        gap = np.asarray(connectome.gap, dtype=float)
        syn = np.asarray(connectome.syn, dtype=float)
        inhibitory = np.asarray(connectome.inhibitory, dtype=bool)
        if polarity is None:
            e_pre = np.where(
                inhibitory, params.inhibitory_reversal_mV, params.excitatory_reversal_mV
            )
            reversal = np.broadcast_to(e_pre[None, :], (n, n)).copy()
        else:
            reversal = np.asarray(polarity, dtype=float)
            if reversal.shape != (n, n):
                raise ModwormError(
                    f"polarity must be an (n, n) = ({n}, {n}) matrix of reversal potentials "
                    f"E[post, pre] in mV; got shape {reversal.shape}."
                )
        system = cls(
            neurons=neurons,
            capacitance_nF=jnp.full(n, params.capacitance_nF),
            currents=(
                LeakCurrent(
                    conductance_nS=jnp.full(n, params.leak_conductance_nS),
                    reversal_mV=jnp.full(n, params.leak_reversal_mV),
                ),
                GapJunctions(weights_nS=jnp.asarray(params.gap_conductance_nS * gap)),
            ),
            synapse=GradedSynapses(
                weights_nS=jnp.asarray(params.synapse_conductance_nS * syn.T),
                reversal_mV=jnp.asarray(reversal),
                rise_rate_per_s=jnp.asarray(params.rise_rate_per_s),
                decay_rate_per_s=jnp.asarray(params.decay_rate_per_s),
                sigmoid_slope_per_mV=jnp.asarray(params.sigmoid_slope_per_mV),
                resting_s=jnp.asarray(params.resting_activity),
            ),
            config={
                "connectome": str(getattr(connectome, "name", "custom")),
                "connectome_provenance": str(getattr(connectome, "provenance", "")),
                "parameters": {k: v for k, v in vars(params).items()},
                "ablated_neurons": [],
                "ablated_connections": [],
                "custom_polarity": polarity is not None,
            },
        )
        ablate = list(ablate)
        return system.ablate(ablate) if ablate else system

    @classmethod
    def isolated(
        cls, names: Sequence[str], params: NeuralParameters = BASE_PARAMETERS
    ) -> NervousSystem:
        """Neurons without any connection (base leak and capacitance): for single-neuron
        experiments, e.g. ``NervousSystem.isolated(["AWAL"]).with_channels({"AWAL": AWA()})``.
        """
        neurons = tuple(str(x) for x in names)
        n = len(neurons)
        return cls(
            neurons=neurons,
            capacitance_nF=jnp.full(n, params.capacitance_nF),
            currents=(
                LeakCurrent(
                    conductance_nS=jnp.full(n, params.leak_conductance_nS),
                    reversal_mV=jnp.full(n, params.leak_reversal_mV),
                ),
                GapJunctions(weights_nS=jnp.zeros((n, n))),
            ),
            synapse=GradedSynapses(
                weights_nS=jnp.zeros((n, n)),
                reversal_mV=jnp.zeros((n, n)),
                rise_rate_per_s=jnp.asarray(params.rise_rate_per_s),
                decay_rate_per_s=jnp.asarray(params.decay_rate_per_s),
                sigmoid_slope_per_mV=jnp.asarray(params.sigmoid_slope_per_mV),
                resting_s=jnp.asarray(params.resting_activity),
            ),
            config={"connectome": "isolated", "parameters": dict(vars(params))},
        )

    # ------------------------------------------------------------------ names
    @property
    def n(self) -> int:
        """Number of neurons."""
        return len(self.neurons)

    def index(self, name: str) -> int:
        """Position of a neuron (accepts ``VB1`` and ``VB01``); unknown → closest names."""
        try:
            key = _normalise(name)
        except UnknownNameError:
            key = name
        try:
            return self.neurons.index(key)
        except ValueError:
            hint = name_hint(str(name), self.neurons, what="neuron name")
            raise UnknownNameError(
                f"unknown neuron {name!r}; {hint} This nervous system has {self.n} neurons: "
                "NervousSystem.neurons lists them (on the command line, `modworm neurons` "
                "lists the model's 279)."
            ) from None

    def indices(self, names: Sequence[str]) -> np.ndarray:
        """Positions of several neurons."""
        return np.array([self.index(nm) for nm in names], dtype=int)

    # ------------------------------------------------------------------ variations
    def replace(self, **changes: Any) -> NervousSystem:
        """A copy with some fields replaced (e.g. ``synapse=MySynapse(...)``)."""
        fields = {
            f: getattr(self, f)
            for f in ("neurons", "capacitance_nF", "currents", "synapse", "config", "channels")
        }
        fields.update(changes)
        return NervousSystem(**fields)

    def _map_weights(self, fn) -> NervousSystem:
        currents = tuple(
            eqx.tree_at(lambda c: c.weights_nS, c, fn(c.weights_nS))
            if isinstance(c, GapJunctions)
            else c
            for c in self.currents
        )
        return self.replace(currents=currents, synapse=self._synapse_with(fn))

    def _synapse_with(self, fn):
        syn = self.synapse
        if not hasattr(syn, "weights_nS"):
            raise ModwormError(
                f"cannot ablate: the synapse module {type(syn).__name__} has no `weights_nS` "
                "field (n×n, post × pre); give it one or ablate its weights yourself."
            )
        return eqx.tree_at(lambda c: c.weights_nS, syn, fn(syn.weights_nS))

    def ablate(self, neurons: Iterable[str]) -> NervousSystem:
        """Remove every gap junction and synapse of these neurons, in and out.

        The neurons' own equations stay (docs/equations.md §2, ablation); the resting potentials
        change accordingly (they are recomputed from the new connectivity).
        """
        names = [str(x) for x in neurons]
        idx = self.indices(names)
        keep = np.ones(self.n)
        keep[idx] = 0.0
        mask = jnp.asarray(np.outer(keep, keep))
        cfg = dict(self.config)
        cfg["ablated_neurons"] = list(cfg.get("ablated_neurons", [])) + [
            self.neurons[i] for i in idx
        ]
        return self._map_weights(lambda w: w * mask).replace(config=cfg)

    def ablate_connection(self, pre: str, post: str, kind: str = "both") -> NervousSystem:
        """Remove one connection: the synapse ``pre → post`` and/or their gap junction.

        ``kind`` is ``"syn"``, ``"gap"`` or ``"both"``.
        """
        if kind not in ("syn", "gap", "both"):
            raise ModwormError(f"kind must be 'syn', 'gap' or 'both'; got {kind!r}.")
        i, j = self.index(post), self.index(pre)
        syn_mask = np.ones((self.n, self.n))
        gap_mask = np.ones((self.n, self.n))
        if kind in ("syn", "both"):
            syn_mask[i, j] = 0.0
        if kind in ("gap", "both"):
            gap_mask[i, j] = gap_mask[j, i] = 0.0
        currents = tuple(
            eqx.tree_at(lambda c: c.weights_nS, c, c.weights_nS * gap_mask)
            if isinstance(c, GapJunctions)
            else c
            for c in self.currents
        )
        syn = self._synapse_with(lambda w: w * syn_mask)
        cfg = dict(self.config)
        cfg["ablated_connections"] = list(cfg.get("ablated_connections", [])) + [
            [self.neurons[j], self.neurons[i], kind]
        ]
        return self.replace(currents=currents, synapse=syn, config=cfg)

    # ------------------------------------------------------------------ equations
    def coupling_matrix_nS(self) -> Float[Array, "n n"]:
        """``K``: the sum of the constant matrices of the linear currents (+ their diagonals)."""
        K = jnp.zeros((self.n, self.n))
        for c in self.currents:
            m = c.matrix_nS()
            if m is not None:
                K = K + m
            K = K + jnp.diag(c.diagonal_nS())
        return K

    def constant_offset_pA(self) -> Float[Array, " n"]:
        """``j`` of the linear currents (e.g. ``G_c E_c``)."""
        return sum((c.offset_pA() for c in self.currents), jnp.zeros(self.n))

    def resting_matrix_nS(self) -> Float[Array, "n n"]:
        """The matrix ``G_c I + L + diag(d)`` of the resting-potential solve
        (docs/equations.md §2)."""
        d, _ = self.synapse.resting_terms()
        if self.channels:
            d = d + self.channel_resting_terms()[0]
        return self.coupling_matrix_nS() + jnp.diag(d)

    def resting_potential_mV(
        self, I_ext_pA: Float[Array, "... n"] | float = 0.0
    ) -> Float[Array, "... n"]:
        """``Vth`` for a given input current: the network at rest with ``s = s_eq``.

        Solves ``(G_c I + L + diag(d)) Vth = G_c E_c 1 + b + I_ext`` (docs/equations.md §2);
        broadcasting over leading axes of ``I_ext_pA`` (e.g. a time axis).
        """
        _, b = self.synapse.resting_terms()
        rhs = self.constant_offset_pA() + b + jnp.asarray(I_ext_pA)
        if self.channels:
            rhs = rhs + self.channel_resting_terms()[1]
        R = self.resting_matrix_nS()
        if rhs.ndim == 1:
            return jnp.linalg.solve(R, rhs)
        return jnp.linalg.solve(R, rhs.reshape(-1, self.n).T).T.reshape(rhs.shape)

    def membrane_current_pA(self, V_mV, s, gates=()) -> Float[Array, " n"]:
        """Total intrinsic current ``Σ_m I^m + I^syn (+ Σ I_ch)`` (pA, outward positive).

        ``gates``: the channel state (:meth:`channel_state`), when the system has channels.
        """
        total = self.synapse.current_pA(V_mV, s)
        for c in self.currents:
            total = total + c.current_pA(V_mV)
        if self.channels:
            total = total + self.channel_current_pA(V_mV, gates)
        return total

    def derivatives(self, V_mV, s, I_ext_pA, Vth_mV, V_E_mV=0.0, gates=()):
        """``(dV/dt, ds/dt)`` of Eqs. 1–4 (mV/s, 1/s).

        ``V_E_mV`` is a superposed voltage (proprioceptive feedback, inverse integration):
        every current and the synaptic activity see ``V + V_E`` (docs/equations.md §6, Eqs. 28–31).
        ``gates``: the channel state, for a system with channels (their derivatives are
        :meth:`channel_derivatives`).
        """
        Vsp = V_mV + V_E_mV
        dV = (-self.membrane_current_pA(Vsp, s, gates) + I_ext_pA) / self.capacitance_nF
        ds = self.synapse.activity_derivative(s, Vsp - Vth_mV)
        return dV, ds

    # ------------------------------------------------------------------ channels
    def with_channels(self, membranes: Mapping[str | Sequence[str], Membrane]) -> NervousSystem:
        """A copy where some neurons have non-linear channels (docs/channels.md).

        ``membranes`` maps a neuron name (or a tuple of names sharing one model) to a
        :class:`~modworm.neural.channels.Membrane`, e.g.
        ``{"AWAL": AWA(), "AWAR": AWA(), "AVL": AVL()}``. For each neuron the base leak is
        removed (``replaces_leak``, the default) and the capacitance becomes the
        membrane's; the channel currents enter Eq. 1 and their gates become state.
        Connections are unchanged.
        """
        taken = {i for g in self.channels for i in g.index}
        C = np.asarray(self.capacitance_nF, dtype=float).copy()
        remove_leak = np.zeros(self.n, dtype=bool)
        groups = list(self.channels)
        cfg = dict(self.config)
        described = dict(cfg.get("channels", {}))
        for key, membrane in membranes.items():
            if not isinstance(membrane, Membrane):
                raise ModwormError(
                    f"with_channels: the value for {key!r} must be a "
                    f"modworm.neural.channels.Membrane (e.g. AWA()); got {membrane!r}."
                )
            names = (key,) if isinstance(key, str) else tuple(key)
            idx = [int(i) for i in self.indices(names)]
            again = sorted({self.neurons[i] for i in idx} & {self.neurons[i] for i in taken})
            if again or len(set(idx)) != len(idx):
                raise ModwormError(
                    f"with_channels: neuron(s) {again or names} already have channels; give "
                    "each neuron one Membrane (a Membrane holds any number of channels)."
                )
            taken.update(idx)
            if membrane.capacitance_nF is not None:
                C[idx] = float(membrane.capacitance_nF)
            if membrane.replaces_leak:
                remove_leak[idx] = True
            groups.append(ChannelGroup(membrane=membrane, index=tuple(idx)))
            for i in idx:
                described[self.neurons[i]] = membrane.name
        keep = jnp.asarray(~remove_leak, dtype=float)
        if remove_leak.any() and not any(isinstance(c, LeakCurrent) for c in self.currents):
            raise ModwormError(
                "with_channels: the membrane replaces the leak, but this system has no "
                "LeakCurrent module; use Membrane(..., replaces_leak=False)."
            )
        currents = tuple(
            eqx.tree_at(lambda c: c.conductance_nS, c, c.conductance_nS * keep)
            if isinstance(c, LeakCurrent)
            else c
            for c in self.currents
        )
        cfg["channels"] = described
        return self.replace(
            capacitance_nF=jnp.asarray(C),
            currents=currents,
            channels=tuple(groups),
            config=cfg,
        )

    def channel_free_mask(self) -> np.ndarray:
        """1.0 for neurons without channels, 0.0 for channel neurons (a constant)."""
        mask = np.ones(self.n)
        for g in self.channels:
            mask[g.idx] = 0.0
        return mask

    def max_step_s(self) -> float | None:
        """The smallest ``max_step_s`` of the channel membranes (``None`` without channels)."""
        return min((g.membrane.max_step_s for g in self.channels), default=None)

    def channel_state(self, V_mV):
        """Initial gates: each group's steady state at ``V_mV`` (``()`` without channels)."""
        return tuple(g.membrane.steady_state(V_mV[g.idx]) for g in self.channels)

    def channel_current_pA(self, V_mV, gates) -> Float[Array, " n"]:
        """The channel currents (pA, outward), zero for neurons without channels."""
        out = jnp.zeros(self.n, dtype=jnp.result_type(V_mV, float))
        for g, x in zip(self.channels, gates, strict=True):
            out = out.at[g.idx].add(g.membrane.current_pA(V_mV[g.idx], x))
        return out

    def channel_linearisation(self, V_mV, gates):
        """``(g, j)`` (n): the channel currents ``≈ g ∘ V - j`` near ``V_mV``, gates fixed."""
        dtype = jnp.result_type(V_mV, float)
        G, J = jnp.zeros(self.n, dtype), jnp.zeros(self.n, dtype)
        for g, x in zip(self.channels, gates, strict=True):
            gi, ji = g.membrane.linearise(V_mV[g.idx], x)
            G, J = G.at[g.idx].add(gi), J.at[g.idx].add(ji)
        return G, J

    def channel_derivatives(self, V_mV, gates):
        """``d gates/dt`` (1/s), with the structure of ``gates``."""
        return tuple(
            g.membrane.derivative(V_mV[g.idx], x) for g, x in zip(self.channels, gates, strict=True)
        )

    def advance_channels(self, gates, V_mV, dt_s):
        """Gates after ``dt_s`` with ``V_mV`` held (exact: the gate ODEs are linear)."""
        return tuple(
            g.membrane.advance(x, V_mV[g.idx], dt_s)
            for g, x in zip(self.channels, gates, strict=True)
        )

    def channel_resting_terms(self):
        """``(g_r, j_r)`` (n): each channel neuron linearised at its resting voltage.

        They enter the resting-potential solve (``Vth``) in place of the removed leak,
        and the integrator's preconditioner; zero for the other neurons.
        """
        G, J = jnp.zeros(self.n), jnp.zeros(self.n)
        for g in self.channels:
            gr, jr = g.membrane.resting_terms()
            G, J = G.at[g.idx].add(gr), J.at[g.idx].add(jr)
        return G, J

    def gate_labels(self) -> list[str]:
        """``neuron.channel.gate`` for each gate, in the order of :meth:`flat_gates`."""
        labels = []
        for g in self.channels:
            for i in g.index:
                for c in g.membrane.channels:
                    for k in sorted(c.steady_state(jnp.zeros(1))):
                        labels.append(f"{self.neurons[i]}.{type(c).__name__}.{k}")
        return labels

    def flat_gates(self, gates) -> Float[Array, "... m"]:
        """The gates as one array (last axis in the order of :meth:`gate_labels`)."""
        cols = []
        for grp, x in zip(self.channels, gates, strict=True):
            for j in range(len(grp.index)):
                for gd in x:
                    for k in sorted(gd):
                        cols.append(gd[k][..., j])
        if not cols:
            return jnp.zeros((0,))
        return jnp.stack(cols, axis=-1)
