"""The training and build tools live in ringcap.training, outside the runtime stages, and packages import no cycle."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "ringcap"
TOOLS = ("train_detector", "train_pose", "train_priors", "build_from_anny")


def ringcap_imports(path: Path) -> set[str]:
    """Every ``ringcap.*`` module a file imports, at any depth of its code (lazy imports included)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("ringcap")}
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("ringcap"):
            found.add(node.module)
    return found


def package_of(path: Path) -> str:
    return path.relative_to(SRC).with_suffix("").parts[0]  # "cameras" for cameras.py, "fit" for fit/stage.py


def test_no_runtime_module_imports_the_training_tools() -> None:
    offenders = {str(p.relative_to(SRC)): sorted(m for m in ringcap_imports(p) if m.startswith("ringcap.training"))
                 for p in SRC.rglob("*.py") if package_of(p) != "training"}
    assert {k: v for k, v in offenders.items() if v} == {}
    for tool in TOOLS:
        assert [p.parent.name for p in SRC.rglob(f"{tool}.py")] == ["training"]


def test_detect_and_models_do_not_import_each_other_in_a_cycle() -> None:
    graph: dict[str, set[str]] = {}
    for path in SRC.rglob("*.py"):
        deps = {m.split(".")[1] for m in ringcap_imports(path) if m.count(".") >= 1}
        graph.setdefault(package_of(path), set()).update(deps - {package_of(path)})
    assert "detect" not in graph["models"] and "pose2d" not in graph["models"]
    assert graph["models"] <= {"errors"}  # the shipped-model resolver needs nothing but the error type


def test_a_tool_runs_as_a_module() -> None:
    done = subprocess.run([sys.executable, "-m", "ringcap.training.train_detector", "--help"], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "--out" in done.stdout


# --- domain randomisation (ringcap.training.randomise) and the ONNX -> torch weight loader -----------------------
def _frame() -> tuple:
    """A 120x160 frame: grey background with a gradient, one 'person' rectangle of its own colour and its mask."""
    import numpy as np

    image = np.zeros((120, 160, 3), np.uint8)
    image[:] = np.linspace(40, 200, 160, dtype=np.uint8)[None, :, None]
    mask = np.zeros((120, 160), bool)
    mask[30:100, 60:90] = True
    image[mask] = (20, 180, 240)
    boxes = np.array([[60.0, 30.0, 90.0, 100.0]])
    return image, mask, boxes


def test_background_is_replaced_only_outside_the_person_masks() -> None:
    import numpy as np

    from ringcap.training.randomise import TEXTURES, procedural_texture, replace_background

    image, mask, _ = _frame()
    rng = np.random.default_rng(0)
    for kind in TEXTURES:
        texture = procedural_texture(image.shape[:2], rng, kind)
        assert texture.shape == image.shape and texture.dtype == np.uint8
        assert texture.std() > 1.0, kind  # a texture, not a flat fill
        out = replace_background(image, mask, texture)
        np.testing.assert_array_equal(out[mask], image[mask])
        np.testing.assert_array_equal(out[~mask], texture[~mask])


def test_person_colour_shift_stays_inside_the_mask() -> None:
    import numpy as np

    from ringcap.training.randomise import shift_person_colours

    image, mask, _ = _frame()
    out = shift_person_colours(image, [mask], np.random.default_rng(3))
    np.testing.assert_array_equal(out[~mask], image[~mask])
    assert np.abs(out[mask].astype(int) - image[mask].astype(int)).mean() > 1.0


def test_randomisation_is_seeded_and_deterministic() -> None:
    import numpy as np

    from ringcap.training.randomise import RandomiseSettings, randomise_frame

    image, mask, boxes = _frame()
    every = RandomiseSettings(background_p=1, person_colour_p=1, colour_p=1, blur_p=1, noise_p=1, jpeg_p=1,
                              crop_p=1, portrait_p=0.5)
    a = randomise_frame(image, [mask], boxes, (96, 128), np.random.default_rng(7), every)
    b = randomise_frame(image, [mask], boxes, (96, 128), np.random.default_rng(7), every)
    c = randomise_frame(image, [mask], boxes, (96, 128), np.random.default_rng(8), every)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert a[0].shape == (96, 128, 3) and a[0].dtype == np.uint8
    assert not np.array_equal(a[0], c[0])


def test_jpeg_blur_noise_change_pixels_but_keep_the_shape() -> None:
    import numpy as np

    from ringcap.training.randomise import blur, jitter_colour, jpeg, sensor_noise

    image, _, _ = _frame()
    rng = np.random.default_rng(1)
    for out in (jpeg(image, 20), blur(image, rng, 9), blur(image, rng, 9), sensor_noise(image, rng),
                jitter_colour(image, rng)):
        assert out.shape == image.shape and out.dtype == np.uint8
        assert np.abs(out.astype(int) - image.astype(int)).mean() > 0.2
    # blur smooths the person's sharp edge: the strongest horizontal step gets smaller
    step = np.abs(np.diff(image.astype(int), axis=1)).max()
    assert np.abs(np.diff(blur(image, np.random.default_rng(0), 9).astype(int), axis=1)).max() < step


def test_crop_letterbox_keeps_boxes_on_the_person() -> None:
    import numpy as np

    from ringcap.detect.detector import PAD_VALUE
    from ringcap.training.randomise import crop_letterbox

    image, mask, boxes = _frame()
    out_hw = (96, 128)
    for seed in range(40):
        rng = np.random.default_rng(seed)
        portrait = seed % 2 == 0
        out, b = crop_letterbox(image, boxes, out_hw, rng, portrait=portrait, min_scale=0.5)
        assert out.shape == (*out_hw, 3)
        if portrait:  # a 9:16 window letterboxed into 4:3: padding on the right
            assert (out[:, -10:] == PAD_VALUE).all()
        assert b.shape[1] == 4 and len(b) <= 1
        if len(b):
            x0, y0, x1, y1 = b[0]
            assert 0 <= x0 < x1 <= out_hw[1] and 0 <= y0 < y1 <= out_hw[0]
            # inside the box the person's colour dominates (the box followed the pixels through crop and resize)
            patch = out[int(y0) + 1:int(y1) - 1, int(x0) + 1:int(x1) - 1].reshape(-1, 3).astype(int)
            assert (np.abs(patch - (20, 180, 240)).sum(axis=1) < 60).mean() > 0.8


def test_onnx_weights_load_into_the_torch_net_and_reproduce_the_export(tmp_path: Path) -> None:
    import numpy as np
    import onnxruntime as ort
    import torch

    from ringcap.training.nets import TinyDetector, YoloxContract, export_onnx, load_onnx_weights

    torch.manual_seed(0)
    source = TinyDetector()
    for m in source.modules():  # non-trivial BatchNorm statistics, so that folding matters
        if isinstance(m, torch.nn.BatchNorm2d):
            m.running_mean.uniform_(-0.5, 0.5)
            m.running_var.uniform_(0.5, 2.0)
            m.weight.data.uniform_(0.5, 1.5)
            m.bias.data.uniform_(-0.2, 0.2)
    path = tmp_path / "det.onnx"
    export_onnx(YoloxContract(source), torch.zeros(1, 3, 64, 96), path, "output", dynamic_batch=False)
    loaded = load_onnx_weights(TinyDetector(), path).eval()
    x = np.random.default_rng(0).uniform(0, 255, (1, 3, 64, 96)).astype(np.float32)
    ref = ort.InferenceSession(str(path)).run(None, {"input": x})[0]
    with torch.no_grad():
        out = YoloxContract(loaded)(torch.from_numpy(x)).numpy()
    assert np.abs(ref).max() > 0.1
    np.testing.assert_allclose(out, ref, atol=1e-4)
    fresh = YoloxContract(TinyDetector().eval())(torch.from_numpy(x)).detach().numpy()
    assert np.abs(fresh - ref).max() > 1e-2  # the comparison can fail: another net's output differs
