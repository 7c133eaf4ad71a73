"""A scenario's [robot] table -> Plant: a named model, a URDF arm or an assembly of modules."""
from __future__ import annotations

from functools import lru_cache

import dataclasses

import numpy as np

from . import friction as friction_mod
from .chain import Chain
from .modules import JointSpec, LinkSpec, assemble
from .plant import CHAIN, Plant, build_plant
from .urdf import load_urdf, shipped_urdf, SHIPPED_URDFS


def assemble_modules(spec: dict) -> Chain:
    """The chain of a validated ``robot.modules`` table (raises modules.AssemblyError)."""
    mods = []
    for m in spec["modules"]:
        if m["kind"] == "joint":
            mods.append(JointSpec(axis=tuple(m["axis"]), rotor_inertia=m["rotor_inertia"], gear_ratio=m["gear_ratio"]))
        else:
            mods.append(LinkSpec(offset=tuple(m["offset"]), mass=m["mass"], com=tuple(m["com"]),
                                 inertia=np.array(m["inertia"], dtype=float), twist=tuple(m["twist"])))
    return assemble(mods, gravity=spec["gravity"], base_xyz=spec["base"]["xyz"], base_rpy=spec["base"]["rpy"])


@lru_cache(maxsize=32)
def _load(path: str, tip_link, gravity: tuple):
    src = shipped_urdf(path) if path in SHIPPED_URDFS else path
    return load_urdf(src, tip_link=tip_link, gravity=gravity)


def load_urdf_arm(spec: dict):
    """The UrdfArm of a validated ``robot.urdf`` table (raises urdf.UrdfError)."""
    return _load(spec["urdf"], spec.get("tip_link"), tuple(spec["gravity"]))


def _with_armature(chain: Chain, armature: list[float]) -> Chain:
    links = tuple(dataclasses.replace(lk, armature=a) for lk, a in zip(chain.links, armature))
    return Chain(links=links, gravity=chain.gravity, name=chain.name)


def plant_of(robot: str, spec: dict, joints: list[dict]) -> Plant:
    """The plant of a scenario's robot: ``robot`` the label, ``spec`` the [robot] table, ``joints``
    the joint modules' properties (friction; rotor inertia x gear ratio^2 as armature)."""
    friction = friction_mod.table([j["friction"] for j in joints])
    if "modules" in spec:                          # the joint modules carry their own armature
        return Plant(robot, CHAIN, assemble_modules(spec), np.zeros(8), friction)
    armature = [j["gear_ratio"] ** 2 * j["rotor_inertia"] for j in joints]
    if "urdf" in spec:
        chain = _with_armature(load_urdf_arm(spec).chain, armature)
        return Plant(robot, CHAIN, chain, np.zeros(8), friction)
    plant = build_plant(spec["model"], friction)
    if any(armature):
        plant = Plant(plant.name, CHAIN, _with_armature(plant.chain, armature), plant.cf_params, friction)
    return plant
