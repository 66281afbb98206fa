"""A scene's semantic instances as topvnav's categories: what the ground-truth and simulated
detectors see of habitat-sim's HM3D and MP3D scenes.

HM3D-Semantics names its instances freely (``armchair``, ``office chair``, ``couch``), MP3D
by its mpcat40 classes; :data:`ALIASES_FILE` (``semantic_aliases.json``, a data file with
its own ``about``) reads those names as topvnav's categories. An episode's own goal
instances (``goals[*].object_id``) are its goal category whatever they are called: the
evaluation marks them before any alias. A name that means no category is passed on as it
is and counted per episode (``unmapped_instances`` in the records).

A scene whose semantic annotation did not load is refused with the reason and the fix
(:func:`check_loaded`): with habitat-lab's default scene dataset habitat-sim looks for
``.house``, ``.scn`` or ``_semantic.*`` files next to a scene, and HM3D ships
``X.semantic.txt`` / ``X.semantic.glb``, which only its scene dataset config loads.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Optional, Tuple

from . import _native

__all__ = ["ALIASES_FILE", "HM3D_SCENE_DATASET", "SemanticsMissing", "category_name", "check_loaded",
           "load_aliases", "scene_instances"]

#: The alias table shipped with the package.
ALIASES_FILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "semantic_aliases.json")

#: Where habitat-sim's datasets_download puts HM3D's scene dataset config (the override's value).
HM3D_SCENE_DATASET = "data/scene_datasets/hm3d/hm3d_annotated_basis.scene_dataset_config.json"

#: The largest alias file read (the shipped one is 5 kB).
MAX_ALIASES_BYTES = 1 << 20


class SemanticsMissing(RuntimeError):
    """A scene came without semantic objects, so no built-in detector could see anything."""


def _fail(path: str, why: str) -> ValueError:
    return ValueError(f"{path}: {why}")


def load_aliases(path: Optional[str] = None) -> Dict[str, str]:
    """The alias table ``path`` (default :data:`ALIASES_FILE`) as ``{name: category}``,
    lowercase names; every category's own name, with spaces for underscores, included. A
    malformed file, an unknown category or a name listed under two categories is refused,
    naming the file and the entry."""
    path = path or ALIASES_FILE
    try:
        size = os.stat(path).st_size
        if size > MAX_ALIASES_BYTES:
            raise _fail(path, f"{size} bytes, more than an alias table's {MAX_ALIASES_BYTES}")
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except OSError as e:
        raise _fail(path, f"cannot read the alias table: {e.strerror or e}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise _fail(path, f"not JSON: {e}") from None
    table = data.get("aliases") if isinstance(data, dict) else None
    if not isinstance(table, dict):
        raise _fail(path, 'needs an object "aliases": {category: [names]}')
    known = set(_native.dataset_categories("all"))
    out = {c.replace("_", " "): c for c in known}
    out.update({c: c for c in known})
    listed: Dict[str, str] = {}
    for category, names in table.items():
        if category not in known:
            raise _fail(path, f'aliases.{category}: not a topvnav category (known: {", ".join(sorted(known))})')
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise _fail(path, f"aliases.{category}: needs a list of names")
        for raw in names:
            name = raw.strip().lower()
            if listed.get(name, category) != category:
                raise _fail(path, f"aliases: {raw!r} is listed under both {listed[name]} and {category}")
            listed[name] = category
            out[name] = category
    return out


def _names(category: Any) -> List[str]:
    """The names habitat-sim gives an instance's category: MP3D's mpcat40 class first (its
    ``name()`` is the raw Matterport label), then the annotation's own name."""
    names = []
    try:
        names.append(str(category.name("mpcat40")))
    except (TypeError, ValueError, RuntimeError):
        pass
    names.append(str(category.name()))
    return [n.strip().lower() for n in names if n and n.strip()]


def category_name(category: Any, aliases: Dict[str, str]) -> str:
    """topvnav's category for a habitat-sim semantic category, or its own name (lowercase)
    when it means none (the evaluation counts those)."""
    names = _names(category)
    for name in names:
        if name in aliases:
            return aliases[name]
    return names[-1] if names else ""


def scene_instances(semantic_scene: Any, aliases: Dict[str, str]) -> List[Tuple[int, str]]:
    """The scene's instances as ``(semantic id, name)``: a topvnav category's name where the
    alias table has one, the annotation's own name otherwise."""
    out = []
    for obj in semantic_scene.objects:
        if obj is None or obj.category is None:
            continue
        sid = getattr(obj, "semantic_id", None)
        out.append((int(sid) if sid is not None else int(obj.id.split("_")[-1]), category_name(obj.category, aliases)))
    return out


def check_loaded(semantic_scene: Any, scene_id: str, scene_dataset: str) -> None:
    """Refuses a scene without semantic objects, naming the scene, the scene dataset config
    it was loaded with and the override that loads HM3D's semantics."""
    objects = [o for o in (getattr(semantic_scene, "objects", None) or []) if o is not None]
    if objects:
        return
    raise SemanticsMissing(
        f"scene {scene_id} has no semantic objects (loaded with the scene dataset config {scene_dataset!r}), so "
        "the ground-truth and simulated detectors would see nothing. HM3D's semantics (X.semantic.txt, "
        "X.semantic.glb) load only through its scene dataset config: add --override "
        f"habitat.simulator.scene_dataset={HM3D_SCENE_DATASET} (where datasets_download put hm3d; for HM3D "
        "v0.2 data/scene_datasets/hm3d_v0.2/hm3d_annotated_basis.scene_dataset_config.json), and check that the "
        "scene's .semantic.txt and .semantic.glb were downloaded (--uids hm3d_val_v0.2 has them); MP3D's need "
        "X.house next to X.glb. With --detector http the detector reads colour and no semantics are needed "
        "(docs/habitat.md)"
    )
