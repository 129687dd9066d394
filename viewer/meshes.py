"""The robot's own geometry: the visual meshes of a URDF arm, placed in the viewer's model.

``urdf_meshes`` reads the arm's URDF with pinocchio (``pin.buildGeomFromUrdf``, VISUAL: coal
loads each mesh file, STL, DAE or OBJ, through assimp, scaled by the file's ``scale``), locks the
same ``fixed_joints`` as the core (``pin.buildReducedModel`` with the geometry, so a locked
finger's mesh moves to its parent joint at the locked position), and attaches every mesh to the
joint of the same name in the core's model (``spacerobot.dynamics.build_model``); a mesh of the
URDF's root link goes to the base joint, at the arm's mount. The viewers then place each mesh
by the forward kinematics of that model (``Skeleton.mesh_poses``), the same poses as the sticks.

The visual meshes of real arms are large (example-robot-data's Panda: 134 913 triangles,
10 MB of DAE), so the viewers draw them decimated to a triangle budget by vertex clustering
(``decimate``). Geometric primitives (URDF box, cylinder, sphere visuals) are not drawn: a
link without a mesh is drawn as sticks.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pinocchio as pin


@dataclass(frozen=True)
class LinkMesh:
    """One visual mesh fixed to joint ``joint`` of the viewer's model.

    Attributes: ``name`` (pinocchio's geometry name: the URDF link and an index), ``joint``,
    ``placement`` (pose of the mesh frame in the joint frame), ``vertices`` (V, 3) in the mesh
    frame (m) and ``faces`` (F, 3) vertex indices.
    """

    name: str
    joint: int
    placement: pin.SE3
    vertices: np.ndarray
    faces: np.ndarray


def _package_dirs(urdf: Path) -> list[str]:
    """Folders in which ``package://NAME/...`` is looked up: every folder above the URDF file
    (pinocchio looks for ``DIR/NAME``), e.g. example-robot-data's ``share`` folder."""
    return [str(p) for p in urdf.resolve().parents]


def _triangles(geometry) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices and faces of a triangle mesh (coal's, or hpp-fcl's with pin 3: a BVH model),
    None for other geometries (primitives)."""
    if not hasattr(geometry, "tri_indices") or geometry.num_tris == 0:
        return None
    faces = np.empty((geometry.num_tris, 3), dtype=np.int64)
    for k in range(geometry.num_tris):  # as pinocchio's MeshcatVisualizer reads them
        tri = geometry.tri_indices(k)
        faces[k] = tri[0], tri[1], tri[2]
    return np.array(geometry.vertices(), dtype=float), faces


def urdf_meshes(desc, model: pin.Model) -> tuple[LinkMesh, ...]:
    """The visual meshes of ``desc``'s URDF arms on ``model`` (built from ``desc`` by the core).

    ``()`` when the robot has no URDF arm (the paper's DH arm) or no mesh; when the meshes of an
    arm cannot be read (a missing file), a warning and none for that arm: the viewers then draw
    sticks.
    """
    out = []
    for arm in desc.chains():
        if arm.urdf is not None:
            out += _arm_meshes(arm, model)
    return tuple(out)


def _arm_meshes(arm, model: pin.Model) -> list[LinkMesh]:
    """The meshes of one URDF arm, each fixed to its joint of ``model``."""
    path = Path(arm.urdf.path)
    try:
        urdf = pin.buildModelFromUrdf(str(path))
        geom = pin.buildGeomFromUrdf(urdf, str(path), pin.GeometryType.VISUAL,
                                     package_dirs=_package_dirs(path))
    except (RuntimeError, ValueError, OSError) as exc:
        warnings.warn(f"{path}: visual meshes not read, drawing sticks ({exc})", stacklevel=3)
        return []
    if arm.urdf.fixed_joints:
        urdf, geom = pin.buildReducedModel(urdf, geom, [urdf.getJointId(j)
                                                        for j in arm.urdf.fixed_joints],
                                           pin.neutral(urdf))
    prefix = f"{arm.name}." if arm.name else ""
    roots = [j for j in arm.urdf.joints if j.parent < 0]
    base_joint = int(model.parents[model.getJointId(prefix + roots[0].name)])
    mount = pin.SE3(np.array(arm.rotation, dtype=float), np.asarray(arm.mount, dtype=float))
    out = []
    for obj in geom.geometryObjects:
        mesh = _triangles(obj.geometry)
        if mesh is None:
            continue
        if obj.parentJoint == 0:  # the URDF's root link: fixed to the base, at the mount
            joint, placement = base_joint, mount * obj.placement
        else:
            joint = model.getJointId(prefix + urdf.names[obj.parentJoint])
            placement = obj.placement
        out.append(LinkMesh(f"{prefix}{obj.name}", int(joint), pin.SE3(placement), *mesh))
    return out


def decimate(vertices: np.ndarray, faces: np.ndarray, cell: float):
    """Vertex clustering: merge the vertices in each cube of side ``cell`` (m) into their
    mean, drop the triangles that collapse or repeat and the unused vertices. Returns
    ``(vertices, faces)``."""
    keys = np.floor(vertices / cell).astype(np.int64)
    _, cluster = np.unique(keys, axis=0, return_inverse=True)
    cluster = cluster.ravel()
    merged = np.zeros((cluster.max() + 1, 3))
    np.add.at(merged, cluster, vertices)
    merged /= np.bincount(cluster)[:, None]
    tri = cluster[faces]
    tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 2] != tri[:, 0])]
    _, first = np.unique(np.sort(tri, axis=1), axis=0, return_index=True)
    tri = tri[np.sort(first)]
    used, tri = np.unique(tri, return_inverse=True)
    return merged[used], tri.reshape(-1, 3)


def within_budget(meshes, max_triangles: int, size: float):
    """``meshes`` decimated with one cell size for all, the finest of ``size`` (m, the robot's
    size) times 1e-3, 1.5e-3, 2.25e-3, ... that leaves at most ``max_triangles`` in all;
    unchanged if they already fit. Returns ``(meshes, cell)`` (cell 0 when unchanged)."""
    if sum(len(m.faces) for m in meshes) <= max_triangles:
        return tuple(meshes), 0.0
    cell = 1e-3 * size
    while True:
        out = tuple(replace(m, **dict(zip(("vertices", "faces"),
                                          decimate(m.vertices, m.faces, cell))))
                    for m in meshes)
        if sum(len(m.faces) for m in out) <= max_triangles:
            return out, cell
        cell *= 1.5
