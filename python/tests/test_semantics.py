"""The alias table that reads HM3D's and MP3D's annotation names as topvnav's categories
(topvnav.semantics): what it maps, what it refuses, and how a scene is read through it."""

import json

import pytest

from topvnav import dataset_categories
from topvnav.semantics import ALIASES_FILE, SemanticsMissing, category_name, check_loaded, load_aliases, scene_instances


class Category:
    """habitat-sim's category as habitat-sim answers for MP3D (name('mpcat40') the class,
    name() the raw label) or, without mpcat40, for HM3D (one name whatever the mapping)."""

    def __init__(self, raw, mpcat40=None):
        self.raw, self.mpcat40 = raw, mpcat40

    def name(self, mapping=""):
        return self.mpcat40 if mapping == "mpcat40" and self.mpcat40 is not None else self.raw


class Obj:
    def __init__(self, sid, category):
        self.semantic_id, self.id, self.category = sid, f"0_0_{sid}", category


class Scene:
    def __init__(self, objects):
        self.objects = objects


def test_hm3d_annotators_names_read_as_the_six_goal_categories():
    aliases = load_aliases()
    cases = {
        "armchair": "chair", "Office Chair": "chair", "couch": "sofa", "sectional sofa": "sofa",
        "double bed": "bed", "potted plant": "plant", "toilet": "toilet", "tv": "tv_monitor",
        "television": "tv_monitor", "monitor": "tv_monitor", "chest of drawers": "chest_of_drawers",
        "tv monitor": "tv_monitor", "coffee table": "coffee_table", "table": "table",
    }
    for raw, want in cases.items():
        assert category_name(Category(raw), aliases) == want, raw
    # Every goal category of HM3D and MP3D has its own name and at least one more.
    listed = json.load(open(ALIASES_FILE))["aliases"]
    for goal in dataset_categories("hm3d"):
        assert goal in listed and len(listed[goal]) >= 3, goal
    # A name no alias knows stays what it is (the evaluation counts it as unmapped).
    assert category_name(Category("Wall Panel "), aliases) == "wall panel"


def test_mp3ds_mpcat40_class_wins_over_its_raw_label():
    aliases = load_aliases()
    assert category_name(Category("dresser drawer", "chest_of_drawers"), aliases) == "chest_of_drawers"
    assert category_name(Category("kitchen counter", "counter"), aliases) == "counter"
    assert category_name(Category("couch", "misc"), aliases) == "sofa"  # mpcat40 'misc' means nothing


def test_a_scenes_instances_by_semantic_id():
    scene = Scene([Obj(3, Category("armchair")), None, Obj(7, Category("ceiling")), Obj(9, Category("bed"))])
    assert scene_instances(scene, load_aliases()) == [(3, "chair"), (7, "ceiling"), (9, "bed")]


def test_a_scene_without_semantic_objects_names_the_fix():
    check_loaded(Scene([Obj(1, Category("bed"))]), "hm3d/val/a/a.basis.glb", "default")
    for empty in (Scene([]), Scene([None, None])):
        with pytest.raises(SemanticsMissing) as e:
            check_loaded(empty, "hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb", "default")
        text = str(e.value)
        assert "scene hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb has no semantic objects" in text
        assert "scene dataset config 'default'" in text
        assert "--override habitat.simulator.scene_dataset=data/scene_datasets/hm3d/" \
               "hm3d_annotated_basis.scene_dataset_config.json" in text


@pytest.mark.parametrize("content, field", [
    ("{", "not JSON"),
    ('{"aliases": []}', '"aliases"'),
    ('{"aliases": {"armchairs": ["x"]}}', "aliases.armchairs: not a topvnav category"),
    ('{"aliases": {"chair": "armchair"}}', "aliases.chair: needs a list of names"),
    ('{"aliases": {"chair": ["seat"], "seating": ["Seat"]}}', "'Seat' is listed under both chair and seating"),
])
def test_a_malformed_alias_table_is_refused_naming_the_file_and_entry(tmp_path, content, field):
    path = tmp_path / "mine.json"
    path.write_text(content)
    with pytest.raises(ValueError) as e:
        load_aliases(str(path))
    assert str(path) in str(e.value) and field in str(e.value), str(e.value)


def test_a_missing_alias_table_is_named(tmp_path):
    with pytest.raises(ValueError, match="nowhere.json: cannot read the alias table"):
        load_aliases(str(tmp_path / "nowhere.json"))


def test_the_shipped_table_lists_no_name_twice():
    listed = json.load(open(ALIASES_FILE))["aliases"]
    names = [n.strip().lower() for ns in listed.values() for n in ns]
    assert len(names) == len(set(names)), sorted(n for n in names if names.count(n) > 1)
    known = set(dataset_categories("all"))
    assert set(listed) <= known
