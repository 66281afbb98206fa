"""The paper's benchmarks as habitat-lab configurations: one entry each for HM3D ObjectNav v1
(the paper's HM3D numbers), HM3D ObjectNav v2 and MP3D ObjectNav, with where the data comes
from. ``python -m topvnav.habitat --benchmark NAME`` runs one; ``--list-benchmarks`` prints
them with their download commands.

habitat-lab 0.3.3 ships ``objectnav_hm3d.yaml`` (v1 episodes) and ``objectnav_mp3d.yaml``;
HM3D v2 is the same task config with the v2 episodes' ``data_path``. None of them names a
scene dataset, and habitat-sim then loads no HM3D semantics (:mod:`topvnav.semantics`):
both HM3D entries add the ``scene_dataset`` override. Scenes and episodes are licensed by
their owners; nothing here downloads them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List

__all__ = ["BENCHMARKS", "Benchmark", "describe"]

_EPISODES = "https://dl.fbaipublicfiles.com/habitat/data/datasets/objectnav"
_DOWNLOAD = "python -m habitat_sim.utils.datasets_download --username <api-token-id> --password <api-token-secret>"


@dataclass(frozen=True)
class Benchmark:
    """One benchmark: habitat-lab's task config, the overrides that make it this benchmark,
    and the commands that fetch its data (run from the folder that holds ``data/``)."""

    #: What it is, in a line.
    title: str
    #: habitat-lab's task config.
    config: str
    #: Overrides applied before the user's own.
    overrides: List[str]
    #: The episodes' split for the paper's numbers.
    split: str
    #: Shell commands that put the scenes and episodes where the config reads them.
    data: List[str] = field(default_factory=list)

    def arguments(self) -> List[str]:
        """The runner's arguments for this benchmark."""
        out = ["--config", self.config]
        for o in [f"habitat.dataset.split={self.split}", *self.overrides]:
            out += ["--override", o]
        return out


BENCHMARKS: Dict[str, Benchmark] = {
    "hm3d-v1": Benchmark(
        title="HM3D ObjectNav v1 val (2,000 episodes, 20 scenes, 6 goals; HM3D v0.1 with semantics v0.1): the "
        "paper's HM3D table",
        config="benchmark/nav/objectnav/objectnav_hm3d.yaml",
        overrides=["habitat.simulator.scene_dataset=data/scene_datasets/hm3d/hm3d_annotated_basis.scene_dataset_config.json"],
        split="val",
        data=[
            f"{_DOWNLOAD} --uids hm3d_val_v0.1 --data-path data/",
            f"wget {_EPISODES}/hm3d/v1/objectnav_hm3d_v1.zip && mkdir -p data/datasets/objectnav/hm3d && "
            "unzip objectnav_hm3d_v1.zip -d data/datasets/objectnav/hm3d && "
            "mv data/datasets/objectnav/hm3d/objectnav_hm3d_v1 data/datasets/objectnav/hm3d/v1",
        ],
    ),
    "hm3d-v2": Benchmark(
        title="HM3D ObjectNav v2 val (1,000 episodes, 36 scenes, 6 goals; HM3D v0.2 with semantics v0.2)",
        config="benchmark/nav/objectnav/objectnav_hm3d.yaml",
        overrides=[
            # Quoted: hydra's override grammar refuses braces in a bare value.
            "habitat.dataset.data_path='data/datasets/objectnav/hm3d/v2/{split}/{split}.json.gz'",
            "habitat.simulator.scene_dataset=data/scene_datasets/hm3d_v0.2/hm3d_annotated_basis.scene_dataset_config.json",
        ],
        split="val",
        data=[
            f"{_DOWNLOAD} --uids hm3d_val_v0.2 --data-path data/",
            "ln -sfn ../versioned_data/hm3d-0.2/hm3d data/scene_datasets/hm3d_v0.2  "
            "# v2 episodes name scenes hm3d_v0.2/val/...",
            f"wget {_EPISODES}/hm3d/v2/objectnav_hm3d_v2.zip && mkdir -p data/datasets/objectnav/hm3d && "
            "unzip objectnav_hm3d_v2.zip -d data/datasets/objectnav/hm3d && "
            "mv data/datasets/objectnav/hm3d/objectnav_hm3d_v2 data/datasets/objectnav/hm3d/v2",
        ],
    ),
    "mp3d": Benchmark(
        title="MP3D ObjectNav val (2,195 episodes, 11 scenes, 21 goals): the paper's MP3D table",
        config="benchmark/nav/objectnav/objectnav_mp3d.yaml",
        overrides=[],
        split="val",
        data=[
            "python download_mp.py --task habitat -o data/scene_datasets/mp3d  # Matterport's script, after "
            "signing its terms; unzip so that data/scene_datasets/mp3d/SCENE/SCENE.{glb,house,navmesh} exist",
            f"wget {_EPISODES}/m3d/v1/objectnav_mp3d_v1.zip && mkdir -p data/datasets/objectnav/mp3d && "
            "unzip objectnav_mp3d_v1.zip -d data/datasets/objectnav/mp3d/v1  # data/datasets/objectnav/mp3d/v1/val/"
            "val.json.gz must then exist (move the files up if the archive adds a folder)",
        ],
    ),
}


def _shell_word(arg: str) -> str:
    """``arg`` as a shell reads it back: bare when it can be, else in double quotes (no
    argument here holds ``"``, ``$`` or a backquote)."""
    return arg if all(c.isalnum() or c in "-_./=:," for c in arg) else f'"{arg}"'


def describe() -> str:
    """Every benchmark with its command and its data, as ``--list-benchmarks`` prints it."""
    lines = []
    for name, b in BENCHMARKS.items():
        lines += [f"{name}: {b.title}", f"  python -m topvnav.habitat --benchmark {name} --out runs/{name} --limit 20",
                  "  is: --config " + " ".join(map(_shell_word, b.arguments()[1:])),
                  "  data (from the folder that holds data/):"]
        lines += [f"    {d}" for d in b.data]
        lines.append("")
    lines.append("A first try: --limit 20, or --shard 0/50. Scenes: https://matterport.com/habitat-matterport-3d-"
                 "research-dataset (HM3D), https://niessner.github.io/Matterport/ (MP3D); episodes: habitat-lab's "
                 "DATASETS.md. docs/habitat.md explains.")
    return "\n".join(lines)
