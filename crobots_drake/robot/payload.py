"""A carried payload as a body of the robot: mass, centre of mass, inertia, geometry.

A :class:`PayloadBody` is welded to the robot's TCP frame by
:func:`crobots_drake.robot.model.AddRobot` (so every plant of the robot --
the scene, the checker's reduced scene, the simulated plant and the
controller model -- carries it): a rigid body of the robot's model instance,
named after the payload, whose body frame is the TCP frame, with its mass at
``p_TcpCm`` and its rotational inertia about that centre of mass (TCP axes),
and, when the payload has one, a collision (and visual) shape posed at
``X_TcpG``. Being welded to the TCP, which is welded to the last moving link,
the payload belongs to that link's welded group: Drake never checks it
against the tool (it is gripped: it touches the tool by construction), and
checks it against the cell and the other links like the tool.
"""

import dataclasses

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction
from pydrake.multibody.tree import RotationalInertia, SpatialInertia

#: RGBA of a payload's drawing.
PAYLOAD_COLOR = (0.2, 0.55, 0.85, 1.0)


@dataclasses.dataclass(frozen=True)
class PayloadBody:
    """A payload the robot carries at its TCP.

    Attributes
    ----------
    name : str
        The body's name (the cell's payload name: reports and
        ``allowed_collisions`` use it).
    mass : float
        kg, > 0.
    p_TcpCm : np.ndarray
        (3,) m, the centre of mass in the TCP frame.
    I_Cm : np.ndarray
        (3, 3) kg·m², rotational inertia about the centre of mass in TCP
        axes (zeros: a point mass).
    shape : pydrake.geometry.Shape or None
        Collision geometry (Box, Cylinder, Sphere), None for none.
    X_TcpG : RigidTransform
        The shape's pose in the TCP frame.
    """
    name: str
    mass: float
    p_TcpCm: np.ndarray
    I_Cm: np.ndarray
    shape: object = None
    X_TcpG: RigidTransform = dataclasses.field(default_factory=RigidTransform)

    def spatial_inertia(self):
        """The body's SpatialInertia about the TCP origin, TCP axes."""
        I = np.asarray(self.I_Cm, float)
        return SpatialInertia.MakeFromCentralInertia(
            float(self.mass), np.asarray(self.p_TcpCm, float),
            RotationalInertia(I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]))


def add_payload_body(plant, instance, tcp_frame, payload):
    """Adds ``payload`` (PayloadBody) to ``plant`` (not finalized), welded to the
    frame ``tcp_frame`` of ``instance``; its shape is registered when the plant
    has a SceneGraph. Returns the body."""
    body = plant.AddRigidBody(payload.name, instance, payload.spatial_inertia())
    plant.WeldFrames(plant.GetFrameByName(tcp_frame, instance), body.body_frame(),
                     RigidTransform())
    if payload.shape is not None and plant.geometry_source_is_registered():
        plant.RegisterCollisionGeometry(body, payload.X_TcpG, payload.shape,
                                        f"{payload.name}_collision", CoulombFriction(0.5, 0.5))
        plant.RegisterVisualGeometry(body, payload.X_TcpG, payload.shape,
                                     f"{payload.name}_visual", np.asarray(PAYLOAD_COLOR))
    return body


__all__ = ["PAYLOAD_COLOR", "PayloadBody", "add_payload_body"]
