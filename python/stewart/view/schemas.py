"""JSON schemas of the MCAP channels: Foxglove's where they exist, ROS 2 messages' shapes else.

Written here from the messages' published definitions (``foxglove.FrameTransforms`` of
``foxglove.FrameTransform``, ``foxglove.SceneUpdate`` with the primitives it uses,
``foxglove.Log``; ROS 2's ``geometry_msgs/msg/WrenchStamped``, ``sensor_msgs/msg/JointState``)
and one of our own, ``stewart/msg/SupervisorState``. Each field has one type and each object its
properties, as Foxglove's JSON schema reader requires (it refuses ``"type": [...]`` and objects
without ``properties``). A value a sample lacks (NaN) is ``null`` in the messages: JSON has no
NaN; a strict validator refuses those messages, Foxglove reads them.
"""

from __future__ import annotations

from typing import Any

_NUMBER = {"type": "number"}
_ANY_OBJECT = {"type": "object", "properties": {}}
"""A primitive kind the export never fills (its array is always empty)."""


def _object(title: str | None = None, **properties: Any) -> dict[str, Any]:
    schema: dict[str, Any] = {"type": "object", "properties": properties}
    if title:
        schema["title"] = title
    return schema


def _array(items: dict[str, Any]) -> dict[str, Any]:
    return {"type": "array", "items": items}


_FOXGLOVE_TIME = _object(
    "time",
    sec={"type": "integer", "minimum": 0},
    nsec={"type": "integer", "minimum": 0, "maximum": 999_999_999},
)
_ROS_TIME = _object(
    "builtin_interfaces/msg/Time",
    sec={"type": "integer"},
    nanosec={"type": "integer", "minimum": 0, "maximum": 999_999_999},
)
_VECTOR3 = _object("foxglove.Vector3", x=_NUMBER, y=_NUMBER, z=_NUMBER)
_QUATERNION = _object("foxglove.Quaternion", x=_NUMBER, y=_NUMBER, z=_NUMBER, w=_NUMBER)
_POSE = _object("foxglove.Pose", position=_VECTOR3, orientation=_QUATERNION)
_COLOR = _object("foxglove.Color", r=_NUMBER, g=_NUMBER, b=_NUMBER, a=_NUMBER)
_HEADER = _object("std_msgs/msg/Header", stamp=_ROS_TIME, frame_id={"type": "string"})

FRAME_TRANSFORM = _object(
    "foxglove.FrameTransform",
    timestamp=_FOXGLOVE_TIME,
    parent_frame_id={"type": "string"},
    child_frame_id={"type": "string"},
    translation=_VECTOR3,
    rotation=_QUATERNION,
)
FRAME_TRANSFORMS = _object("foxglove.FrameTransforms", transforms=_array(FRAME_TRANSFORM))
_ARROW = _object(
    "foxglove.ArrowPrimitive",
    pose=_POSE,
    shaft_length=_NUMBER,
    shaft_diameter=_NUMBER,
    head_length=_NUMBER,
    head_diameter=_NUMBER,
    color=_COLOR,
)
_LINE = _object(
    "foxglove.LinePrimitive",
    type={"type": "integer", "description": "0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"},
    pose=_POSE,
    thickness=_NUMBER,
    scale_invariant={"type": "boolean"},
    points=_array(_object("foxglove.Point3", x=_NUMBER, y=_NUMBER, z=_NUMBER)),
    color=_COLOR,
    colors=_array(_COLOR),
    indices=_array({"type": "integer", "minimum": 0}),
)
_ENTITY = _object(
    "foxglove.SceneEntity",
    timestamp=_FOXGLOVE_TIME,
    frame_id={"type": "string"},
    id={"type": "string"},
    lifetime=_object("duration", sec={"type": "integer"}, nsec={"type": "integer"}),
    frame_locked={"type": "boolean"},
    metadata=_array(
        _object("foxglove.KeyValuePair", key={"type": "string"}, value={"type": "string"})
    ),
    arrows=_array(_ARROW),
    cubes=_array(_ANY_OBJECT),
    spheres=_array(_ANY_OBJECT),
    cylinders=_array(_ANY_OBJECT),
    lines=_array(_LINE),
    triangles=_array(_ANY_OBJECT),
    texts=_array(_ANY_OBJECT),
    models=_array(_ANY_OBJECT),
)
SCENE_UPDATE = _object(
    "foxglove.SceneUpdate",
    deletions=_array(
        _object(
            "foxglove.SceneEntityDeletion",
            timestamp=_FOXGLOVE_TIME,
            type={"type": "integer"},
            id={"type": "string"},
        )
    ),
    entities=_array(_ENTITY),
)
LOG = _object(
    "foxglove.Log",
    timestamp=_FOXGLOVE_TIME,
    level={"type": "integer", "description": "1 DEBUG, 2 INFO, 3 WARNING, 4 ERROR, 5 FATAL"},
    message={"type": "string"},
    name={"type": "string"},
    file={"type": "string"},
    line={"type": "integer", "minimum": 0},
)
_ROS_VECTOR3 = _object("geometry_msgs/msg/Vector3", x=_NUMBER, y=_NUMBER, z=_NUMBER)
WRENCH_STAMPED = _object(
    "geometry_msgs/msg/WrenchStamped",
    header=_HEADER,
    wrench=_object("geometry_msgs/msg/Wrench", force=_ROS_VECTOR3, torque=_ROS_VECTOR3),
)
JOINT_STATE = _object(
    "sensor_msgs/msg/JointState",
    header=_HEADER,
    name=_array({"type": "string"}),
    position=_array(_NUMBER),
    velocity=_array(_NUMBER),
    effort=_array(_NUMBER),
)
SUPERVISOR_STATE = _object(
    "stewart/msg/SupervisorState",
    header=_HEADER,
    code={"type": "integer", "description": "0 ready .. 5 fault (docs/formats.md)"},
    state={"type": "string"},
)

SCHEMAS = {
    s["title"]: s
    for s in (
        FRAME_TRANSFORMS,
        SCENE_UPDATE,
        LOG,
        WRENCH_STAMPED,
        JOINT_STATE,
        SUPERVISOR_STATE,
    )
}
"""Every channel's schema by its name (the MCAP schema's name, encoding ``jsonschema``)."""
