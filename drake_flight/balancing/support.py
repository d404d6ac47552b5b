"""How the balancer's robot stands (Nava et al. 2016, Sec. V): the rigid setup welds the
stance soles to an anchored body with SAP weld constraints; the contact setup stands the
feet on a rigid-hydroelastic ground slab (compliant-hydroelastic soles, SAP contact with
friction: the paper's Gazebo setup). The robot's self-collisions are excluded in both.
"""

import logging
from functools import cached_property
from typing import Any

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Box,
    CollisionFilterDeclaration,
    GeometrySet,
    HalfSpace,
    ProximityProperties,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import ContactResults, CoulombFriction
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import LeafSystem

from drake_flight.balancing.kernels import WELDED_CHAIN, floating_state_of_welded
from drake_flight.core.errors import ConfigError
from drake_flight.core.kernels import argument_types
from drake_flight.humanoid.plant import posed_context


class _NoDeformableHalfSpaceWarning(logging.Filter):
    """Drops Drake's "half spaces are not currently supported for deformable contact"
    warning (printed at every context creation): the scenarios have no deformables."""

    def filter(self, record):
        return "half spaces are not currently supported for deformable" not in record.getMessage()


logging.getLogger("drake").addFilter(_NoDeformableHalfSpaceWarning())


def foot_collision_geometries(plant, model, robot, foot_name):
    """Collision geometries of a foot: on the sole frame's body or a body welded to it
    (URDF soles are often separate welded links)."""
    foot = next(f for f in robot.feet if f.name == foot_name)
    sole_body = plant.GetFrameByName(foot.frame, model).body()
    return [
        g
        for body in plant.GetBodiesWeldedTo(sole_body)
        for g in plant.GetCollisionGeometriesForBody(body)
    ]


def foot_friction(plant, scene_graph, model, robot, foot_name):
    """Coulomb friction coefficient (dynamic) of a foot's collision geometry; None when
    it has none."""
    inspector = scene_graph.model_inspector()
    for geometry in foot_collision_geometries(plant, model, robot, foot_name):
        friction = inspector.GetProximityProperties(geometry).GetPropertyOrDefault(
            "material", "coulomb_friction", None
        )
        if friction is not None:
            return friction.dynamic_friction()
    return None


def add_sole_box_if_missing(plant, model, robot, foot_name):
    """A foot with no collision geometry (e.g. a mesh-free URDF) gets a compliant-
    hydroelastic box of the robot YAML's sole length x width and ``sole_material``
    (thickness, modulus, dissipation, friction), its bottom face on the sole frame."""
    if foot_collision_geometries(plant, model, robot, foot_name):
        return
    foot = next(f for f in robot.feet if f.name == foot_name)
    sole = plant.GetFrameByName(foot.frame, model)
    material = robot.sole_material
    thickness_m = material.thickness_m
    properties = ProximityProperties()
    friction = material.friction_coefficient
    AddContactMaterial(
        dissipation=material.hunt_crossley_dissipation_s_per_m,
        friction=CoulombFriction(friction, friction),
        properties=properties,
    )
    AddCompliantHydroelasticProperties(
        resolution_hint=thickness_m,
        hydroelastic_modulus=material.hydroelastic_modulus_Pa,
        properties=properties,
    )
    X_body_box = sole.GetFixedPoseInBodyFrame() @ RigidTransform([0, 0, thickness_m / 2])
    plant.RegisterCollisionGeometry(
        sole.body(),
        X_body_box,
        Box(foot.length_m, foot.width_m, thickness_m),
        f"{foot_name}_sole_box",
        properties,
    )


def add_ground(plant, scene_graph, model, robot, scenario):
    """A rigid-hydroelastic half space z <= 0 (the soles' height; Meshcat shows a 10 m
    slab), cheaper in contact with the compliant soles than a box.

    Its friction is chosen so that Drake's combination with the stance feet's
    (2 mu_g mu_f / (mu_g + mu_f)) equals ``scenario.ground_friction_coefficient``."""
    mu = scenario.ground_friction_coefficient
    mu_feet = {foot_friction(plant, scene_graph, model, robot, f) for f in scenario.feet}
    mu_feet.discard(None)
    if len(mu_feet) > 1:
        raise ConfigError(
            "balancing.robot", "stance feet with one friction coefficient", sorted(mu_feet)
        )
    mu_ground = mu
    if mu_feet:
        mu_f = mu_feet.pop()
        if not mu < 2 * mu_f:
            raise ConfigError(
                "balancing.ground_friction_coefficient",
                f"below 2 x the feet's coefficient {mu_f:g} (Drake combines "
                "the two as 2 mu_g mu_f / (mu_g + mu_f))",
                mu,
            )
        mu_ground = mu * mu_f / (2 * mu_f - mu)
    properties = ProximityProperties()
    AddContactMaterial(friction=CoulombFriction(mu_ground, mu_ground), properties=properties)
    AddRigidHydroelasticProperties(properties=properties)
    plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform(), HalfSpace(), "ground", properties
    )
    ground, slab = RigidTransform([0, 0, -0.5]), Box(10.0, 10.0, 1.0)  # what Meshcat shows
    plant.RegisterVisualGeometry(
        plant.world_body(), ground, slab, "ground", np.array([0.85, 0.85, 0.8, 1.0])
    )


def exclude_self_collisions(plant, scene_graph, model):
    """No contact between the robot's own collision geometries (the swinging foot against
    the stance foot): neither of the paper's simulators has self-collision."""
    geometries = [
        g
        for b in plant.GetBodyIndices(model)
        for g in plant.GetCollisionGeometriesForBody(plant.get_body(b))
    ]
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(GeometrySet(geometries))
    )


def sole_frame(robot, foot_name):
    """The sole frame's name of the robot YAML's foot ``foot_name``."""
    return next(f.frame for f in robot.feet if f.name == foot_name)


def weld_soles(plant, model, robot, feet, control_plant, x0):
    """Each stance sole welded (SAP weld constraint) where it is at ``x0`` (a state of
    ``control_plant``) to an anchor body that is itself welded to the world. (Drake
    1.51's pip build crashes on a weld constraint whose body is the world itself; an
    anchored body works.)"""
    anchor = plant.AddRigidBody(
        "rigid_support",
        plant.AddModelInstance("rigid_support"),
        SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1),
    )
    plant.WeldFrames(plant.world_frame(), anchor.body_frame())
    context = posed_context(control_plant, None, state=x0)
    for name in feet:
        sole = plant.GetFrameByName(sole_frame(robot, name), model)
        X_W_sole = control_plant.GetFrameByName(sole.name()).CalcPoseInWorld(context)
        plant.AddWeldConstraint(anchor, X_W_sole, sole.body(), sole.GetFixedPoseInBodyFrame())


class WeldedSoleState:
    """The robot with its stance sole welded into ``plant``'s kinematic tree (its only
    model: the joints are its whole state) seen as the controller's floating-base robot:
    ``floating_state`` maps joint positions and velocities to the state of the
    ``BalancingModel``'s plant (base pose and twist from the fixed sole), ``welded_state``
    the other way. Sets ``context`` (its own context of ``plant``)."""

    def __init__(self, plant: Any, instance: Any, robot: Any, model: Any) -> None:
        self.plant, self.model = plant, model
        self.context = plant.CreateDefaultContext()
        joints = [plant.GetJointByName(j, instance) for j in robot.joint_names()]
        self.jq = np.array([j.position_start() for j in joints])
        self.jv = np.array([j.velocity_start() for j in joints])
        if plant.num_positions() != len(joints) or plant.num_velocities() != len(joints):
            raise ValueError("the welded plant must hold the robot's controlled joints alone")
        self.base, self.instance = plant.GetBodyByName(robot.base_link, instance), instance

    @cached_property
    def chain(self) -> np.ndarray | None:
        """The ``kernels.WELDED_CHAIN`` group of the joints from the base to the body
        welded to the world (what ``compiled_floating_state`` walks; built on first use),
        or None when a joint on the way is neither revolute nor a weld (then only
        ``from_welded`` serves)."""
        plant, m = self.plant, self.model
        world = plant.world_body().index()
        in_tree = [plant.get_joint(i) for i in plant.GetJointIndices(self.instance)]
        welds = [j for j in in_tree if j.parent_body().index() == world]
        if len(welds) != 1:
            return None
        by_child = {j.child_body().index(): j for j in in_tree if j not in welds}
        body, path = welds[0].child_body(), []
        while body.index() != self.base.index():
            joint = by_child.get(body.index())
            if joint is None:
                return None
            path.append(joint)
            body = joint.parent_body()
        path.reverse()
        k = len(path)
        index, rate = np.full(k, -1), np.full(k, -1)
        axes, X_PF, X_MC = np.zeros((k, 3)), np.zeros((k, 3, 4)), np.zeros((k, 3, 4))
        for i, joint in enumerate(path):
            X = joint.frame_on_parent().GetFixedPoseInBodyFrame()
            if joint.type_name() == "revolute":
                axes[i], index[i], rate[i] = (
                    joint.revolute_axis(),
                    joint.position_start(),
                    joint.velocity_start(),
                )
            elif joint.type_name() == "weld":
                X = X @ joint.X_FM()
            else:
                return None
            X_PF[i] = X.GetAsMatrix34()
            X_MC[i] = joint.frame_on_child().GetFixedPoseInBodyFrame().inverse().GetAsMatrix34()
        X_W_body = plant.EvalBodyPoseInWorld(self.context, welds[0].child_body())
        return WELDED_CHAIN.pack(
            {"n": len(self.jq), "k": k},
            welded_q=self.jq,
            welded_v=self.jv,
            model_q=m.joint_q,
            model_v=m.joint_v,
            model_nq=m.nq,
            joint=index,
            joint_v=rate,
            axis=axes,
            X_PF=X_PF,
            X_MC=X_MC,
            X_W_welded=X_W_body.GetAsMatrix34(),
        )

    def kernel_signatures(self) -> list:
        """What ``compiled_floating_state`` compiles, as ``core.kernels.CompileBeside``
        takes it (none without a chain)."""
        if self.chain is None:
            return []
        n = len(self.jq)
        return [(floating_state_of_welded, argument_types(np.zeros(2 * n), self.chain))]

    def compiled_floating_state(self, x_welded: np.ndarray) -> np.ndarray:
        """``from_welded`` by the compiled forward kinematics of the base-to-sole chain
        (``kernels.floating_state_of_welded``; tests hold the two to 1e-12), or by
        ``from_welded`` when the chain has other joints."""
        if self.chain is None:
            return self.from_welded(x_welded)
        return floating_state_of_welded(x_welded, self.chain)

    def floating_state(self, q_j: np.ndarray, q_j_dot: np.ndarray) -> np.ndarray:
        """The controller model's state at joint positions ``q_j`` and velocities
        ``q_j_dot`` (the robot's joint order)."""
        n = len(self.jq)
        x = np.empty(2 * n)
        x[self.jq], x[n + self.jv] = q_j, q_j_dot
        return self.from_welded(x)

    def from_welded(self, x_welded: np.ndarray) -> np.ndarray:
        """The controller model's state at the welded plant's state ``x_welded``."""
        plant, ctx, m, n = self.plant, self.context, self.model, len(self.jq)
        plant.SetPositionsAndVelocities(ctx, x_welded)
        q_j, q_j_dot = x_welded[self.jq], x_welded[n + self.jv]
        X = plant.EvalBodyPoseInWorld(ctx, self.base)
        V = plant.EvalBodySpatialVelocityInWorld(ctx, self.base)
        x = np.zeros(m.nq + m.nv)
        x[0:4], x[4:7] = X.rotation().ToQuaternion().wxyz(), X.translation()
        x[m.joint_q] = q_j
        v_full = x[m.nq :]
        v_full[0:3], v_full[3:6] = V.rotational(), V.translational()
        v_full[m.joint_v] = q_j_dot
        return x

    def welded_state(self, x: np.ndarray) -> np.ndarray:
        """The welded plant's state at the controller model's state ``x``."""
        m, n = self.model, len(self.jq)
        out = np.empty(2 * n)
        out[self.jq], out[n + self.jv] = x[m.joint_q], x[m.nq :][m.joint_v]
        return out


class FloatingStateOfWeldedRobot(LeafSystem):
    """Input ``welded_state`` (the plant state of a ``WeldedSoleState``'s plant); output
    ``state``: the controller model's floating-base state it implies (a function of the
    input alone: the controller's tick and the state logger at the same instant share one
    evaluation)."""

    def __init__(self, welded: WeldedSoleState) -> None:
        super().__init__()
        self.welded, n = welded, len(welded.jq)
        self.DeclareVectorInputPort("welded_state", 2 * n)
        m = welded.model
        self.DeclareVectorOutputPort(
            "state",
            m.nq + m.nv,
            self._calc,
            prerequisites_of_calc={self.all_input_ports_ticket()},
        )

    def _calc(self, context, output):
        output.SetFromVector(
            self.welded.compiled_floating_state(self.get_input_port().Eval(context))
        )


class SoleNormalForces(LeafSystem):
    """The ground's normal force on each stance foot, as simulated: input
    ``contact_results`` (the plant's ``ContactResults``), output ``normal_force`` (one per
    foot of ``feet``, N: the world-z force on the foot's collision geometries,
    hydroelastic or point contact)."""

    def __init__(self, plant: Any, scene_graph: Any, model: Any, robot: Any, feet: list) -> None:
        super().__init__()
        inspector = scene_graph.model_inspector()
        self.foot_of_geometry = {
            g: k
            for k, name in enumerate(feet)
            for g in foot_collision_geometries(plant, model, robot, name)
        }
        self.foot_of_body = {
            plant.GetBodyFromFrameId(inspector.GetFrameId(g)).index(): k
            for g, k in self.foot_of_geometry.items()
        }
        self.n = len(feet)
        self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareVectorOutputPort("normal_force", self.n, self._calc)

    def _calc(self, context, output):
        results = self.get_input_port().Eval(context)
        f = np.zeros(self.n)
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface, F_z = info.contact_surface(), info.F_Ac_W().translational()[2]
            for geometry, sign in ((surface.id_M(), 1.0), (surface.id_N(), -1.0)):
                if geometry in self.foot_of_geometry:
                    f[self.foot_of_geometry[geometry]] += sign * F_z
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            F_z = info.contact_force()[2]  # on body B
            for body, sign in ((info.bodyB_index(), 1.0), (info.bodyA_index(), -1.0)):
                if body in self.foot_of_body:
                    f[self.foot_of_body[body]] += sign * F_z
        output.SetFromVector(f)
