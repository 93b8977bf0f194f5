"""Offscreen rendering of ``sacrl/DrakeReach-v0`` (``render_mode="rgb_array"``, for
``sacrl.video``).

Drake's own ``RenderEngineVtk`` with the EGL backend, a fixed offscreen ``ColorRenderCamera``.
The route is Drake's renderer rather than a matplotlib stick figure because it works headless
here (EGL needs no X display; the GLX backend fails without one, hence EGL named explicitly),
draws the URDF's own link geometry with depth and shading, and is fast on the CPU (Mesa):
about 7 ms a 320x240 frame and 17-20 ms a 480x360 one, measured on a 2-core machine busy
with other work (the first frame of an env about 0.1-0.2 s more). It draws a second,
kinematic-only plant of the same URDF (no dynamics, no reward: ``render`` copies the
simulated joint positions into it), so the simulated diagram has no SceneGraph, hence no
contact and no rendering cost in ``step``. The picture: the arm, a small blue sphere at the
end effector, the goal as a small green sphere inside a translucent green sphere of radius
``success_tolerance`` (the end-effector marker inside it = reached), and a grey floor.
Without ``render_mode`` nothing of this is built.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sacrl.envs.drake_arm import EE_FRAME, URDF_PATH

# Rendering: a fixed camera in front of the arm and to its right, aimed at the workspace.
CAMERA_EYE = np.array([1.35, -1.05, 0.95])
CAMERA_TARGET = np.array([0.3, 0.0, 0.4])
CAMERA_FOV_Y = np.pi / 4  # rad
RENDER_WIDTH, RENDER_HEIGHT = 480, 360


def look_at(eye: np.ndarray, target: np.ndarray) -> Any:
    """Camera pose in the world; Drake's camera frame has +z forward, +x right, +y down."""
    from pydrake.math import RigidTransform, RotationMatrix

    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    return RigidTransform(RotationMatrix(np.column_stack([right, down, forward])), eye)


class Renderer:
    """Offscreen RenderEngineVtk (EGL) view of a kinematic copy of the arm plus markers."""

    def __init__(self, width: int, height: int, success_tolerance: float) -> None:
        from pydrake.geometry import (
            Box,
            ClippingRange,
            ColorRenderCamera,
            LightParameter,
            MakeRenderEngineVtk,
            RenderCameraCore,
            RenderEngineVtkParams,
            Sphere,
        )
        from pydrake.math import RigidTransform
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
        from pydrake.multibody.tree import SpatialInertia
        from pydrake.systems.framework import DiagramBuilder
        from pydrake.systems.sensors import CameraInfo

        if width <= 0 or height <= 0:
            raise ValueError(f"width and height must be > 0: {width}, {height}")
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        (self._arm,) = Parser(plant).AddModels(str(URDF_PATH))
        markers = plant.AddModelInstance("markers")
        goal = plant.AddRigidBody("goal", markers, SpatialInertia.SolidSphereWithMass(1.0, 0.02))
        plant.RegisterVisualGeometry(
            goal, RigidTransform(), Sphere(0.02), "goal", np.array([0.1, 0.8, 0.1, 1.0])
        )
        plant.RegisterVisualGeometry(
            goal, RigidTransform(), Sphere(success_tolerance), "goal_tolerance",
            np.array([0.1, 0.8, 0.1, 0.25]),
        )  # fmt: skip
        plant.RegisterVisualGeometry(
            plant.GetBodyByName(EE_FRAME), RigidTransform(), Sphere(0.045), "ee",
            np.array([0.1, 0.3, 1.0, 1.0]),
        )  # fmt: skip
        plant.RegisterVisualGeometry(
            plant.world_body(), RigidTransform([0.3, 0.0, -0.005]), Box(2.4, 2.4, 0.01),
            "floor", np.array([0.85, 0.85, 0.8, 1.0]),
        )  # fmt: skip
        plant.Finalize()
        # A headlight plus a light from above, so the floor is not dark at a grazing angle.
        lights = [
            LightParameter(type="directional", frame="camera", direction=[0, 0, 1], intensity=0.6),
            LightParameter(
                type="directional", frame="world", direction=[0.3, 0.4, -1], intensity=0.6
            ),
        ]
        params = RenderEngineVtkParams(backend="EGL", lights=lights)
        scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(params))
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self._plant, self._scene_graph, self._goal = plant, scene_graph, goal
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._sg_context = scene_graph.GetMyContextFromRoot(self._context)
        core = RenderCameraCore(
            "vtk", CameraInfo(int(width), int(height), CAMERA_FOV_Y), ClippingRange(0.05, 10.0),
            RigidTransform(),
        )  # fmt: skip
        self._camera = ColorRenderCamera(core, False)
        self._X_WC = look_at(CAMERA_EYE, CAMERA_TARGET)

    def render(self, q: np.ndarray, goal: np.ndarray) -> np.ndarray:
        from pydrake.math import RigidTransform

        self._plant.SetPositions(self._plant_context, self._arm, q)
        self._plant.SetFreeBodyPose(self._plant_context, self._goal, RigidTransform(goal))
        query = self._scene_graph.get_query_output_port().Eval(self._sg_context)
        image = query.RenderColorImage(self._camera, self._scene_graph.world_frame_id(), self._X_WC)
        return np.ascontiguousarray(np.asarray(image.data)[..., :3], dtype=np.uint8)
