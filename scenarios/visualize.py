"""A Meshcat recording of a run, saved as a self-contained HTML page that opens offline.

The logged plant state is replayed through a visual twin of the plant (the same bodies and
joints with geometry, in its own diagram with a SceneGraph), at `fps` frames per second; the
propeller force is drawn as a red arrow from the platform centre (1 m per `newtons_per_metre`
N), the torque's horizontal part as a green one. Meshcat's server binds to localhost only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.geometry import Cylinder, Meshcat, MeshcatParams, MeshcatVisualizer, Rgba
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from diagrams.closed_loop import Trajectories
from diagrams.config import ClosedLoopConfig
from diagrams.crane_arm import uses_crane_inputs
from drake_systems.crane_plant import add_crane_multibody_plant
from drake_systems.sam_plant import add_sam_multibody_plant


def _quaternion_matrix(q) -> np.ndarray:
    from pydrake.common.eigen_geometry import Quaternion

    q = np.asarray(q, dtype=float)
    return RotationMatrix(Quaternion(q / np.linalg.norm(q))).matrix()


def _arrow_pose(origin, direction) -> RigidTransform:
    """A frame at `origin` whose z axis points along `direction`."""
    norm = np.linalg.norm(direction)
    if norm < 1e-12:
        return RigidTransform(origin)
    return RigidTransform(RotationMatrix.MakeFromOneVector(direction / norm, 2), origin)


def save_html(config: ClosedLoopConfig, trajectories: Trajectories, path: Path, *,
              fps: float = 30.0, newtons_per_metre: float = 20.0) -> Path:
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    if uses_crane_inputs(config):
        # positions relative to the suspension point S (the crane plant's frame)
        add_crane_multibody_plant(config.plant, plant=plant)
    else:
        add_sam_multibody_plant(config.plant, plant)
    meshcat = Meshcat(MeshcatParams(host="localhost", port=None))
    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    platform = plant.GetBodyByName("platform")

    for name, colour in (("force", Rgba(0.9, 0.1, 0.1, 1.0)), ("torque", Rgba(0.1, 0.7, 0.2, 1.0))):
        meshcat.SetObject(f"/wrench/{name}/shaft", Cylinder(0.03, 1.0), colour)
    meshcat.SetCameraPose([8.0, -8.0, -2.0], [0.0, 0.0, -7.0])

    t = trajectories.time
    times = np.arange(t[0], t[-1], 1.0 / fps)
    indices = np.minimum(np.searchsorted(t, times), len(t) - 1)
    visualizer.StartRecording(set_transforms_while_recording=False)
    recording = visualizer.get_mutable_recording()
    state = trajectories["state"]
    wrench = trajectories["wrench"]
    for time, k in zip(times, indices, strict=True):
        context.SetTime(float(time))
        plant.SetPositions(plant_context, state[k, :plant.num_positions()])
        diagram.ForcedPublish(context)
        X_WB = plant.EvalBodyPoseInWorld(plant_context, platform)
        R_WB = X_WB.rotation().matrix()
        frame = recording.frame(float(time))
        for name, vector in (("force", R_WB @ wrench[k, :3]),
                             ("torque", R_WB @ np.array([wrench[k, 3], wrench[k, 4], 0.0]))):
            length = max(np.linalg.norm(vector) / newtons_per_metre, 1e-3)
            recording.SetTransform(frame, f"/wrench/{name}",
                                   _arrow_pose(X_WB.translation(), vector))
            recording.SetTransform(frame, f"/wrench/{name}/shaft",
                                   RigidTransform([0.0, 0.0, length / 2]))
            recording.SetProperty(frame, f"/wrench/{name}/shaft", "scale", [1.0, 1.0, length])
    visualizer.StopRecording()
    visualizer.PublishRecording()
    html = meshcat.StaticHtml()
    path = Path(path)
    path.write_text(html)
    return path
