"""A synthetic bout for the benchmarks that read one: the demo's, or a short one with demo01's settings.

``make bench`` on a fresh clone has no ``resources/synth/demo01`` (``make demo`` writes it); the benchmarks then
synthesise ``seconds`` of a bout with demo01's seed, cameras and image size into a temporary directory.
"""

from __future__ import annotations

import contextlib
import tempfile
from pathlib import Path
from typing import Iterator

REPO = Path(__file__).resolve().parents[2]


@contextlib.contextmanager
def bout_dir(bout: str | Path | None, seconds: float) -> Iterator[Path]:
    """``bout`` as a directory, or the demo bout of that name under resources/synth/, else a fresh short bout."""
    if bout is not None:
        for candidate in (Path(bout), REPO / "resources" / "synth" / str(bout)):
            if (candidate / "ground_truth").is_dir():
                yield candidate
                return
    from ringcap.synth.bout import SynthSettings, synthesize_bout

    name = str(bout or "demo01")
    with tempfile.TemporaryDirectory() as tmp:
        print(f"(no synthetic bout {name!r} here: synthesising {seconds:g} s with demo01's settings)")
        # config/config.yaml's demo01: seed 1, 30 fps, 4 cameras, 640x480
        synthesize_bout(SynthSettings(name, 1, seconds, fps=30.0, n_cameras=4, width=640, height=480), Path(tmp) / name)
        yield Path(tmp) / name
