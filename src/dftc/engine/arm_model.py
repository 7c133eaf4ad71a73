"""The plant (the truth), the modules' nominal model, apart, and their hardware, from one scenario.

The scenario's arm is the truth. The plant adds what no module knows: the Stribeck friction
term and the tip payload (attached from the start, or picked up at ``payload_at``). The
modules' model is a perturbed copy of the arm without either ([uncertainty], io/realism.py):
link masses, centre-of-mass offsets, inertias, rotor inertias and friction coefficients off
by the declared factors, fixed or drawn. Every random draw here is a uniform of engine/noise.py keyed
by (seed, run 0, joint, signal): one arm realisation per seed, whatever the run; so are each
torque sensor's bias and scale error in the modules' hardware rows (``hardware_rows``).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from dftc.engine import noise
from dftc.io import realism
from dftc.engine import hardware as H
from dftc.robot import friction as fr
from dftc.robot.chain import Chain, Link
from dftc.robot.plant import CHAIN, Plant, local_array

# signal numbers of the arm's draws (the loop's noise streams use others, engine/hardware.py)
D_MASS, D_INERTIA, D_ROTOR, D_VISCOUS, D_COULOMB, D_POS_AMP, D_COM = 1, 2, 3, 4, 5, 6, 7   # D_COM..+2
D_STRIBECK, D_TORQUE_BIAS, D_TORQUE_SCALE, D_PAYLOAD = 10, 11, 12, 13


def draw(seed: int, joint: int, signal: int, half_width: float) -> float:
    """A uniform draw in [-half_width, half_width] of the arm realisation ``seed`` (0 if no spread)."""
    if half_width == 0.0:
        return 0.0
    return half_width * (2.0 * noise.uniform(seed, 0, joint, signal, 0) - 1.0)


def _error(seed: int, i: int, row: dict, key: str, signal: int) -> float:
    return row[key] + draw(seed, i, signal, row[f"{key}_spread"])


def _combined(link: Link, mass: float, at: np.ndarray) -> Link:
    """The link with a point mass ``mass`` rigidly attached at ``at`` (link frame)."""
    m = link.mass + mass
    com = (link.mass * link.com + mass * at) / m
    inertia = link.inertia.copy()
    for mm, c in ((link.mass, link.com), (mass, at)):
        d = c - com
        inertia += mm * (d @ d * np.eye(3) - np.outer(d, d))
    return dataclasses.replace(link, mass=m, com=com, inertia=inertia)


def payload_of(sc, chain: Chain) -> tuple[float, np.ndarray]:
    """(mass, position in the last link's frame) of the scenario's payload."""
    u = sc.uncertainty
    mass = u["payload_mass"] + draw(sc.seed, 0, D_PAYLOAD, u["payload_mass_spread"])
    last = chain.links[-1]
    at = np.array(u["payload_com"], dtype=float) if u["payload_com"] is not None else 2.0 * last.com
    return max(mass, 0.0), at


def _with_links(chain: Chain, links) -> Chain:
    return Chain(links=tuple(links), gravity=chain.gravity, name=chain.name)


def true_plant(sc, plant: Plant) -> tuple[Plant, np.ndarray]:
    """The plant with the payload and the Stribeck term, and the pick-up row for the loop:
    (step of the pick-up, last link's mass, com (3), inertia (9) after it, then the plant's local
    split after it, 4 per joint: M_i, G_i's sin, cos and constant terms); step -1: none.

    A scenario without [uncertainty] keeps its plant as it is (the closed form of configuration A included);
    otherwise the plant is its serial chain, which the perturbed model needs too."""
    pickup = np.full(14 + 4 * plant.n, -1.0)
    if realism.is_ideal(sc.uncertainty, "uncertainty"):
        return plant, pickup
    rows = realism.per_joint(sc.uncertainty, "uncertainty", plant.n)
    friction = plant.friction.copy()
    for i, row in enumerate(rows):
        friction[i, fr.STRIBECK] = row["stribeck"] + draw(sc.seed, i, D_STRIBECK, row["stribeck_spread"])
        friction[i, fr.STRIBECK_VEL] = row["stribeck_velocity"]
    chain = plant.chain
    mass, at = payload_of(sc, chain)
    if mass > 0.0:
        after = _combined(chain.links[-1], mass, at)
        loaded = _with_links(chain, (*chain.links[:-1], after))
        k = int(round(sc.uncertainty["payload_at"] / sc.simulation["dt"]))
        if k == 0:
            chain = loaded
        else:
            pickup[:14] = [k, after.mass, *after.com, *after.inertia.ravel()]
            pickup[14:] = local_array(Plant(plant.name, CHAIN, loaded, plant.cf_params, friction).local_split()).ravel()
    return Plant(plant.name, CHAIN, chain, plant.cf_params, friction), pickup


def model_plant(sc, plant: Plant) -> Plant:
    """The modules' nominal model: the arm as the modules believe it is (no payload, no Stribeck)."""
    if realism.is_ideal(sc.uncertainty, "uncertainty"):
        return plant
    rows = realism.per_joint(sc.uncertainty, "uncertainty", plant.n)
    links = []
    friction = plant.friction.copy()
    for i, (link, row) in enumerate(zip(plant.chain.links, rows)):
        com = np.array(link.com) + np.array(row["com"]) + np.array(
            [draw(sc.seed, i, D_COM + a, row["com_spread"]) for a in range(3)])
        links.append(dataclasses.replace(
            link, mass=link.mass * (1.0 + _error(sc.seed, i, row, "mass", D_MASS)), com=com,
            inertia=link.inertia * (1.0 + _error(sc.seed, i, row, "inertia", D_INERTIA)),
            armature=link.armature * (1.0 + _error(sc.seed, i, row, "rotor_inertia", D_ROTOR))))
        for col, signal in ((fr.VISCOUS, D_VISCOUS), (fr.COULOMB, D_COULOMB), (fr.POS_AMP, D_POS_AMP)):
            friction[i, col] *= 1.0 + row["friction"] + draw(sc.seed, i, signal, row["friction_spread"])
    friction[:, fr.STRIBECK] = 0.0
    return Plant(plant.name, CHAIN, _with_links(plant.chain, links), plant.cf_params, friction)


def hardware_rows(sc, n: int) -> np.ndarray:
    """(n, engine.hardware.N_HW): the [sensors] and [actuators] tables of a scenario, with each joint's drawn
    torque-sensor bias and scale error (``draw``: part of the arm realisation)."""
    sim = sc.simulation
    Ts, dt = sim["control_period"], sim["dt"]
    out = np.zeros((n, H.N_HW))
    for i, (s, a) in enumerate(zip(realism.per_joint(sc.sensors, "sensors", n),
                                   realism.per_joint(sc.actuators, "actuators", n))):
        h = out[i]
        h[H.H_Q_RES] = s["position_resolution"]
        h[H.H_VEL_DIFF] = 1.0 if s["velocity"] == "difference" else 0.0
        h[H.H_VEL_NOISE] = s["velocity_noise"] if s["velocity"] == "measured" else 0.0
        h[H.H_VEL_KEEP] = H.keep(s["velocity_cutoff"], Ts) if s["velocity"] == "difference" else 0.0
        h[H.H_TAU_NOISE] = s["torque_noise"]
        h[H.H_TAU_BIAS] = s["torque_bias"] + draw(sc.seed, i, D_TORQUE_BIAS, s["torque_bias_spread"])
        h[H.H_TAU_SCALE] = s["torque_scale"] + draw(sc.seed, i, D_TORQUE_SCALE, s["torque_scale_spread"])
        h[H.H_TAU_RES] = s["torque_resolution"]
        h[H.H_TAU_KEEP] = H.keep(s["torque_bandwidth"], Ts)
        h[H.H_DELAY] = s["delay"]
        h[H.H_ACT_KEEP] = H.keep(a["bandwidth"], dt)
        h[H.H_ACT_MEAN] = H.step_mean(a["bandwidth"], dt)
        h[H.H_U_RES] = a["resolution"]
    return out
