"""Scenes: the TOML format (schema), the effects a scene calls for, packings and platen seating.

The names a user needs are here: ``load_scene``, ``scene_from_dict``, ``Scene``, ``SceneError`` and
``scene_format_markdown`` (the generated docs/scene-format.md).
"""
from tbbm.scene.schema import Scene, SceneError, load_scene, scene_format_markdown, scene_from_dict

__all__ = ["Scene", "SceneError", "load_scene", "scene_format_markdown", "scene_from_dict"]
