"""``runner=house``: generate one house and write a top-down picture and its MJCF.

Writes ``house_<seed>.png`` (:func:`polo.viz.house_plot.draw_house`) and ``house_<seed>.xml``
into ``output_dir``.
"""

from __future__ import annotations

from pathlib import Path

from polo.errors import PoloError
from polo.provenance import display_path
from polo.viz.house_plot import draw_house


class HouseRunner:
    """Generate house ``seed`` and write its picture and MJCF into ``output_dir``."""

    def __init__(self, *, sim, output_dir: str, seed: int):
        self.sim = sim
        self.output_dir = Path(output_dir)
        self.seed = int(seed)

    def run(self) -> dict:
        self.output_dir.mkdir(parents=True, exist_ok=True)
        house = self.sim.house_for_seed(self.seed)
        episode, truth, note = None, None, None
        try:
            episode = self.sim.house_episodes(self.seed, 1)[0]
            self.sim.reset(episode)
            truth = self.sim.truth
        except PoloError as exc:  # still draw the house, say why there is no episode
            note = str(exc)
        png = self.output_dir / f"house_{self.seed}.png"
        xml = self.output_dir / f"house_{self.seed}.xml"
        draw_house(house, png, episode, truth)
        xml.write_text(house.mjcf)
        out = {
            "png": str(png),
            "xml": str(xml),
            "house_seed": self.seed,
            "episode_id": episode.episode_id if episode else None,
        }
        if note:
            out["note"] = note
        rooms = len(house.rooms)
        print(f"house {self.seed}: {rooms} rooms; picture {display_path(png)}, MJCF "
              f"{display_path(xml)}" + (f" ({note})" if note else ""), flush=True)
        return out
