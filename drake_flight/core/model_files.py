"""Parsing a user's URDF or SDF into a plant, with the joints a paper does not control
locked (made fixed), the same way for every paper."""

import xml.etree.ElementTree as ET
from pathlib import Path

from pydrake.multibody.parsing import Parser

from drake_flight.core.errors import ConfigError

#: Joint types that move (anything else, e.g. fixed, is left alone when locking).
MOVING_JOINT_TYPES = (
    "revolute",
    "continuous",
    "prismatic",
    "revolute2",
    "universal",
    "ball",
    "screw",
)


def locked_model_text(model_path, keep):
    """(text, locked joint names) of a URDF or SDF file with every moving joint not in
    ``keep`` made fixed (its axis and limits dropped); text is None if none was locked.
    The text keeps the file's namespace prefixes (``drake:rotor_inertia``,
    ``drake:gear_ratio``, ...: Drake reads them by prefix), so the kept joints keep
    their drives."""
    for _, (prefix, uri) in ET.iterparse(model_path, events=("start-ns",)):
        if prefix:
            ET.register_namespace(prefix, uri)
    tree = ET.parse(model_path)
    locked = []
    for joint in tree.getroot().iter("joint"):
        if joint.get("type") in MOVING_JOINT_TYPES and joint.get("name") not in keep:
            joint.set("type", "fixed")
            for tag in (
                "axis",
                "axis2",
                "limit",
                "dynamics",
                "calibration",
                "safety_controller",
                "mimic",
            ):
                for child in joint.findall(tag):
                    joint.remove(child)
            locked.append(joint.get("name"))
    if not locked:
        return None, []
    return ET.tostring(tree.getroot(), encoding="unicode"), locked


def model_effort_limits(model_path: Path | str) -> dict[str, float]:
    """{joint: effort limit (N m)} a URDF (``<limit effort>``) or SDF (``<axis><limit>
    <effort>``) file gives; joints without one are absent."""
    limits = {}
    for joint in ET.parse(model_path).getroot().iter("joint"):
        urdf = joint.find("limit")
        value = urdf.get("effort") if urdf is not None else None
        sdf = joint.find("axis/limit/effort")
        if value is None and sdf is not None:
            value = sdf.text
        if value is not None and float(value) > 0:
            limits[joint.get("name")] = float(value)
    return limits


def add_model_file(plant, model_path, keep=(), field="model_file"):
    """Parse a .urdf or .sdf file with one model into ``plant`` (not finalised), every
    moving joint outside ``keep`` locked; returns its model instance. Bad files raise
    ``ConfigError`` naming ``field``."""
    model_path = Path(model_path)
    kind = model_path.suffix.lower().lstrip(".")
    if kind not in ("urdf", "sdf") or not model_path.is_file():
        raise ConfigError(field, "an existing .urdf or .sdf file", str(model_path))
    parser = Parser(plant)
    parser.package_map().PopulateFromFolder(str(model_path.parent))
    try:
        text, _ = locked_model_text(model_path, set(keep))
        models = (
            parser.AddModels(str(model_path))
            if text is None
            else parser.AddModelsFromString(text, kind)
        )
    except (ET.ParseError, RuntimeError) as e:
        raise ConfigError(
            field,
            f"a {kind.upper()} file Drake can parse",
            f"{model_path}: {' '.join(str(e).split())[:300]}",
        ) from e
    if len(models) != 1:
        raise ConfigError(
            field, "a file with exactly one model", f"{model_path}: {len(models)} models"
        )
    return models[0]
