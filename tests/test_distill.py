"""The gait student (``m2r_gym.learning.gait_student``, ``baselines/distill.py``): training lowers the losses
and saves a loadable student; a student fitted to one expert reproduces its gait; predictions are gaits of
any size that follow a relabelling of the modules."""

import csv
import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from m2r_gym import sample_assembly
from m2r_gym.control.cpg import ModuleGait
from m2r_gym.learning.gait_student import GaitStudent
from m2r_gym.search.experts import FORMAT, LIBRARY_SEED, Expert

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "baselines"))
import distill  # noqa: E402

SETTINGS = {"format": FORMAT, "draw_seed": 0, "budget": 2, "episodes": 1, "episode_seconds": 10.0,
            "search_seed": LIBRARY_SEED}  # fmt: skip


def _library(path: Path, pairs: list[tuple]) -> Path:
    """A library file of ``(assembly, gait)`` experts (speeds are made up: no episode is run)."""
    path.write_text("".join(Expert(a, g, 0.1, 0.0, 0.0, SETTINGS).to_line() + "\n" for a, g in pairs))
    return path


def _wrapped(x) -> np.ndarray:
    return np.angle(np.exp(1j * np.asarray(x)))


def test_training_lowers_the_losses_and_saves_a_loadable_student(tmp_path):
    # a gait that is a known function of the tree: amplitude and phase grow with depth, the frequency with the
    # size, and every expert's phases shifted by its own random angle (the same gait: the student must see
    # through it, which only phases relative to the base allow)
    rng = np.random.default_rng(0)
    pairs = []
    for _ in range(30):
        asm = sample_assembly(rng, (3, 8), random_base=True)
        depth = asm.depth()
        pairs.append((asm, ModuleGait(0.3 * asm.n_modules, tuple(0.3 + 0.15 * depth),
                                      tuple(rng.uniform(-np.pi, np.pi) + 0.9 * depth))))  # fmt: skip
    library = _library(tmp_path / "lib.jsonl", pairs)
    out = distill.main(["--library", str(library), "--out", str(tmp_path / "run"), "--steps", "300", "--eval-every",
                        "50", "--val-fraction", "0.3", "--min-speed", "0", "--no-progress"])  # fmt: skip

    run = json.loads((out / "run.json").read_text())
    assert run["algo"] == "gait_student" and run["seed"] == 0 and run["steps"] == 300
    assert run["library"]["lines"] == 30
    assert run["library"]["sha256"] == hashlib.sha256(library.read_bytes()).hexdigest()
    held = [(a, g) for a, g in pairs if int(a.canonical_hash(), 16) < 0.3 * 16**16]
    assert run["experts"] == {"kept": 30, "train": 30 - len(held), "validation": len(held)} and len(held) >= 3
    curve = list(csv.DictReader((out / "learning_curve.csv").open()))
    assert [int(r["step"]) for r in curve] == list(range(0, 301, 50))
    assert float(curve[-1]["train_loss"]) < 0.2 * float(curve[0]["train_loss"])
    assert run["validation_loss"] < 0.05 * float(curve[0]["val_loss"])  # the rule holds on unseen assemblies
    assert run["validation_terms"]["phase"] < 0.05 * float(curve[0]["val_phase"])  # phases too, through the shifts
    assert run["validation_loss"] < 0.2 * run["mean_gait_validation_loss"]  # it learned from the morphology

    student = GaitStudent.load(out)  # the kept checkpoint: it scores the validation loss run.json reports
    val = [Expert(a, g, 0.1, 0.0, 0.0, SETTINGS) for a, g in held]
    assert distill.scored(student, distill.dataset(val))[0] == pytest.approx(run["validation_loss"], rel=1e-5)
    assert GaitStudent.load(out).gait_for(held[0][0]) == student.gait_for(held[0][0])


def test_a_student_fitted_to_one_expert_reproduces_its_gait(tmp_path):
    asm = sample_assembly(np.random.default_rng(1), 6, random_base=True)
    asm = asm.relabel([(m + 3) % 6 for m in range(6)]) if asm.base == 0 else asm  # a base other than module 0
    phases = np.array([3.0, -3.0, 0.4, -1.9, 2.2, -2.6])  # differences to the base that cross ±π
    gait = ModuleGait(2.3, (0.3, 1.3, 0.7, 0.5, 1.1, 0.9), tuple(phases))
    library = _library(tmp_path / "lib.jsonl", [(asm, gait)])
    out = distill.main(["--library", str(library), "--out", str(tmp_path / "run"), "--steps", "400", "--val-fraction",
                        "0", "--min-speed", "0", "--no-progress"])  # fmt: skip

    student = GaitStudent.load(out).gait_for(asm)
    assert student.phases[asm.base] == 0.0
    np.testing.assert_allclose(student.amplitudes, gait.amplitudes, atol=0.01)
    relative = _wrapped(phases - phases[asm.base])  # the expert's phases seen from its base module
    assert np.abs(_wrapped(np.array(student.phases) - relative)).max() < 0.02
    assert student.frequency == pytest.approx(2.3, rel=0.01)


def test_predictions_are_gaits_of_any_size_that_follow_a_relabelling():
    torch.manual_seed(0)
    student = GaitStudent().eval()  # untrained: the structure alone is tested
    rng = np.random.default_rng(2)
    for n in range(3, 9):
        asm = sample_assembly(rng, n, random_base=True)
        gait = student.gait_for(asm)
        assert gait.n_modules == n and gait.phases[asm.base] == 0.0
        assert all(0.1 <= a <= 1.4 for a in gait.amplitudes) and 0.2 <= gait.frequency <= 3.0
        assert all(-np.pi <= p <= np.pi for p in gait.phases) and np.ptp(gait.amplitudes) > 1e-3
        perm = rng.permutation(n)  # module m is renamed perm[m]: its gait entry moves with it
        moved = student.gait_for(asm.relabel(perm))
        np.testing.assert_allclose(np.array(moved.amplitudes)[perm], gait.amplitudes, atol=1e-5)
        np.testing.assert_allclose(_wrapped(np.array(moved.phases)[perm] - gait.phases), 0.0, atol=1e-4)
        assert moved.frequency == pytest.approx(gait.frequency, rel=1e-5)


def test_the_mean_gait_is_the_best_gait_that_ignores_the_morphology():
    """``mean_gait``: no constant gait scores a lower loss on the targets it was computed from (each of its
    amplitude, phases and frequency moved a little scores higher)."""
    rng = np.random.default_rng(1)
    pairs = []
    for _ in range(12):
        asm = sample_assembly(rng, (3, 6), random_base=True)
        n = asm.n_modules
        pairs.append((asm, ModuleGait(rng.uniform(0.5, 2.0), tuple(rng.uniform(0.2, 1.2, n)),
                                      tuple(rng.uniform(-np.pi, np.pi, n)))))  # fmt: skip
    experts = [Expert(a, g, 0.1, 0.0, 0.0, SETTINGS) for a, g in pairs]
    _, target = distill.dataset(experts)
    best = distill.mean_gait(target, len(experts))
    loss = distill.distill_loss(best, target)[0].item()
    rotation = torch.tensor([[np.cos(0.1), -np.sin(0.1)], [np.sin(0.1), np.cos(0.1)]], dtype=torch.float32)
    for moved in (best._replace(amplitude=best.amplitude + 0.05), best._replace(amplitude=best.amplitude - 0.05),
                  best._replace(phase=best.phase @ rotation), best._replace(phase=best.phase @ rotation.T),
                  best._replace(log_frequency=best.log_frequency + 0.05)):  # fmt: skip
        assert distill.distill_loss(moved, target)[0].item() > loss
