"""Where each joint module keeps its parameters and its state, derived from the component declarations.

The compiled loop stores every joint's parameters as one row of a float array and every joint's
state as one row of another. A parameter row is the module's header (which observer and which
controller it runs, and where its recorded signals live), its nominal local model
(components/local_model.py MODEL) and one block per registered observer and controller, the
component's ``columns``. A state row is the module's command and fault estimate, a column that
stays 0, one block per component's ``states``, and then every component's RBF weights in turn.
A joint module reads and writes only its own row; each component only its own blocks.

The built-ins come first, so their columns are fixed: the names below are their places, for
tests and for the centralized unit. User components follow in the order they are registered.
"""
from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from dftc.components import dsmo, dual_loop, local_model, pid, smc, torque_sensor
from dftc.components.declare import FAULT_CENTRES, RECORDED, Component

OBS_LEVEL = 0      # the module's observer: its code among the registered observers
CTRL_KIND = 1      # the module's controller
REC = 2            # the state columns of RECORDED, as floats (a column of zeros where none)
NEEDS_TAU = REC + len(RECORDED)   # 1: the module's observer reads its output-torque sensor
GIVEN_FAULT = NEEDS_TAU + 1       # which fault value the centralized unit hands its observer (0: none)
GIVEN_TORQUE = NEEDS_TAU + 2      # 1: its controller is handed the centralized computed torque
MODEL_START = NEEDS_TAU + 3
MODEL_END = MODEL_START + len(local_model.MODEL)
U = 0              # torque command held until the next sample
FA_HAT = 1         # the module's fault estimate
ZERO = 2           # stays 0: what a signal no selected component records reads
STATE_START = 3
SIZE = {"f": "kf", "g": "kg", "p_observer": "kpo", "p_controller": "kpc"}   # a network's size in the step


@dataclass(frozen=True)
class Layout:
    """Blocks of a module's rows for a list of observer and controller components (built-ins first)."""

    components: tuple[Component, ...]
    params: dict      # (kind, name) -> (start, end) in the parameter row
    states: dict      # (kind, name) -> (start, end) in the state row
    weights: dict     # (kind, name) -> [(network, ...)], in weight order
    n_params: int
    weight_start: int

    @classmethod
    def of(cls, components) -> "Layout":
        params, states, weights = {}, {}, {}
        col, scol = MODEL_END, STATE_START
        for c in components:
            params[c.kind, c.name] = (col, col + len(c.columns))
            col += len(c.columns)
            states[c.kind, c.name] = (scol, scol + len(c.states))
            scol += len(c.states)
            weights[c.kind, c.name] = c.weights
        return cls(tuple(components), params, states, weights, col, scol)

    def weight_offset(self, kind: str, name: str, start: str | None = None) -> str:
        """The start of a component's weights in the state row, as an expression of the networks' sizes
        (``start``: an expression for ``weight_start``, where the loop reads it at run time)."""
        terms = [start or str(self.weight_start)]
        for c in self.components:
            if (c.kind, c.name) == (kind, name):
                break
            terms += [SIZE[w] for w in c.weights]
        return " + ".join(terms)

    def weight_end(self, kind: str, name: str, start: str | None = None) -> str:
        return " + ".join([self.weight_offset(kind, name, start)] + [SIZE[w] for w in self.weights[kind, name]])

    def blocks(self, kind: str, name: str, sizes: dict) -> tuple[int, int, int, int, int, int]:
        """A component's (start, end) of its parameters, its states and its weights, for networks of ``sizes``."""
        w0 = self.weight_start
        for c in self.components:
            if (c.kind, c.name) == (kind, name):
                break
            w0 += sum(sizes[w] for w in c.weights)
        w1 = w0 + sum(sizes[w] for w in self.weights[kind, name])
        return (*self.params[kind, name], *self.states[kind, name], w0, w1)

    def state_width(self, sizes: dict) -> int:
        return self.weight_start + sum(sizes[w] for c in self.components for w in c.weights)

    def initial_state(self, row, q0: float, dq0: float) -> None:
        """Each component's declared initial states into a module's state row (the rest stays as is)."""
        for c in self.components:
            for name, v in c.initial.items():
                row[self.state_column(c.kind, c.name, name)] = q0 if v == "q" else dq0 if v == "dq" else v

    def state_column(self, kind: str, name: str, state: str) -> int:
        c = next(c for c in self.components if (c.kind, c.name) == (kind, name))
        return self.states[kind, name][0] + c.states.index(state)


def _builtin_layout() -> Layout:
    from dftc.components.registry import BUILTIN
    return Layout.of([c for c in BUILTIN if c.kind in ("observer", "controller")])


_B = _builtin_layout()


def _p(kind, name, k):
    return _B.params[kind, name][0] + k


def _s(kind, name, k):
    return _B.states[kind, name][0] + k


(M_NOM, GRAV_SIN, GRAV_COS, GRAV_CONST, FV, FC, FP_AMP, FP_FREQ, FVC, G_NOM, U_MAX, J_ROT, USE_NOMINAL, G_LO,
 G_HI) = (MODEL_START + k for k in range(len(local_model.MODEL)))
(KAPPA1, KAPPA2, SIGMA, ETA_FO, ETA_GO, ETA_PO, LAMBDA, PO_MAX, LEAKAGE_O, E_LEAKAGE_O, WEIGHT_BOUND_O) = (
    _p("observer", "local", k) for k in range(len(dsmo.PARAMS)))
OBS_BW = _p("observer", "torque_sensor", 0)
MODEL_BASED_BW = _p("observer", "model_based", 0)
MOMENTUM_BW = _p("observer", "momentum", 0)
(K1, K2, RHO1, RHO2, MU, ETA_F, ETA_G, ETA_P, PHI, P_DEADZONE, P_MAX, COMPENSATE, LEAKAGE, E_LEAKAGE,
 WEIGHT_BOUND) = (_p("controller", "dftc", k) for k in range(len(dual_loop.PARAMS)))
PID_KP, PID_KI, PID_KD = (_p("controller", "pid", k) for k in (pid.KP, pid.KI, pid.KD))
CT_KP, CT_KD = (_p("controller", "computed_torque", k) for k in range(2))
SMC_LAMBDA, SMC_K, SMC_PHI = (_p("controller", "smc", k) for k in (smc.SMC_LAMBDA, smc.SMC_K, smc.SMC_PHI))
N_PARAMS = _B.n_params     # of the built-ins alone

X1_HAT, X2_HAT, DELTA_HAT, G_HAT_O, E2, V2S, G_RAW_O = (_s("observer", "local", k) for k in range(len(dsmo.STATES)))
MO_INT = _s("observer", "torque_sensor", torque_sensor.MO_INT)
INT_EP, INT_EV, S_P, S_V, UC = (_s("controller", "dftc", k) for k in range(len(dual_loop.STATES)))
PID_INT = _s("controller", "pid", pid.PID_INT)
WEIGHTS = _B.weight_start

OBS_LOCAL, OBS_TORQUE_SENSOR, OBS_MODEL_BASED, OBS_MOMENTUM, OBS_TRUTH = 0, 1, 2, 3, 4
# the GIVEN_FAULT column: 1 + the place of the observer's centre in declare.FAULT_CENTRES
GIVEN_MODEL, GIVEN_MOMENTUM, GIVEN_TRUTH = 1.0, 2.0, 3.0


def given_fault(centre) -> float:
    """The GIVEN_FAULT value of an observer labelled ``centre`` (0: it is handed nothing)."""
    return float(FAULT_CENTRES.index(centre) + 1) if centre in FAULT_CENTRES else 0.0
CTRL_DFTC, CTRL_PID, CTRL_COMPUTED_TORQUE, CTRL_SMC = 0, 1, 2, 3


@njit(cache=True, inline="always")
def weight_offsets(kf, kg, kpo, kpc):
    """Start columns of the built-ins' theta_ifo, theta_igo, theta_ipo (the DSMO) and theta_if,
    theta_ig, theta_ip (the dual loop), and the width of a built-ins-only row."""
    thfo = WEIGHTS
    thgo = thfo + kf
    thpo = thgo + kg
    thf = thpo + kpo
    thg = thf + kf
    thp = thg + kg
    return thfo, thgo, thpo, thf, thg, thp, thp + kpc
