"""The CoachGAN building blocks: teacher (conditional WGAN-GP), ISV maps, serialization."""

import math
import warnings

import numpy as np
import pytest
import torch

from coachgan_envs import ArmSpec, Court, LaunchRanges, Tennis2DEnv
from coachgan_envs.tennis.interception import ball_paths
from coachgan_envs.tennis.solver import find_intercepting_poses
from coachgan_sb3.coachgan import (
    AnalyticFK,
    ConditionalWGANGP,
    ISVChain,
    LearnedFK,
    TeacherEnsemble,
    fit_teachers,
    load_teacher,
)
from coachgan_sb3.coachgan.tennis.isv_maps import (
    ReboundEnsemble,
    ReboundPredictor,
    free_flight_misses,
    near_misses,
)
from coachgan_sb3.serialization import build_module, load_module, module_spec, save_module


def toy_pairs(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Conditions in [0, 1]^5 and samples that are a fixed function of them plus a little noise."""
    rng = np.random.default_rng(seed)
    c = rng.uniform(0, 1, (n, 5))
    x = np.stack([c[:, 0] + c[:, 1], 2 * c[:, 2] - c[:, 3]], axis=1) + rng.normal(0, 0.02, (n, 2))
    return c, x


@pytest.fixture(scope="module")
def toy_teacher() -> ConditionalWGANGP:
    torch.manual_seed(0)
    c, x = toy_pairs(2000)
    teacher = ConditionalWGANGP(5, 2, hidden=(64, 64), learning_rate=1e-3)
    teacher.fit(c, x, n_steps=400, generator=torch.Generator().manual_seed(0))
    return teacher


def test_teacher_generator_learns_the_conditional_samples(toy_teacher):
    c, x = toy_pairs(500, seed=1)
    ct = torch.as_tensor(c, dtype=torch.float32)
    untrained = ConditionalWGANGP(5, 2, hidden=(64, 64))
    untrained.condition_norm.fit(ct)
    untrained.sample_norm.fit(torch.as_tensor(x, dtype=torch.float32))
    with torch.no_grad():
        err = (toy_teacher.generate(ct).numpy() - x).__abs__().mean()
        err0 = (untrained.generate(ct).numpy() - x).__abs__().mean()
    assert err < 0.5 * err0
    assert err < 0.25


def test_teacher_scores_expert_pairs_above_guesses_and_mismatched_pairs(toy_teacher):
    c, x = toy_pairs(500, seed=2)
    ct, xt = torch.as_tensor(c, dtype=torch.float32), torch.as_tensor(x, dtype=torch.float32)
    with torch.no_grad():
        real = toy_teacher.score(ct, xt).mean().item()
        shuffled = toy_teacher.score(ct, xt[torch.randperm(500)]).mean().item()
        far = toy_teacher.score(ct, xt + 1.0).mean().item()
    assert real > shuffled and real > far
    assert 0.7 < real < 1.3  # calibrated on data from the same distribution
    history = toy_teacher.history
    assert len(history["step"]) == 8 and history["step"][-1] == 400
    assert all(np.isfinite(history[k]).all() for k in history)


def test_teacher_save_load_round_trip(toy_teacher, tmp_path):
    path = toy_teacher.save(tmp_path / "teacher.pt")
    loaded = ConditionalWGANGP.load(path)
    c, x = toy_pairs(50, seed=3)
    ct, xt = torch.as_tensor(c, dtype=torch.float32), torch.as_tensor(x, dtype=torch.float32)
    z = torch.randn(50, 16)
    with torch.no_grad():
        assert torch.equal(loaded.score(ct, xt), toy_teacher.score(ct, xt))
        assert torch.equal(loaded.generate(ct, z), toy_teacher.generate(ct, z))
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind


def test_an_ensemble_judges_by_its_members_mean_score_and_loads_back_exactly(tmp_path):
    c, x = toy_pairs(600)
    state = torch.random.get_rng_state()
    kwargs = dict(n_steps=30, members=3, seed=4, hidden=(32, 32))
    ensemble = fit_teachers(c, x, **kwargs)
    assert torch.equal(torch.random.get_rng_state(), state)  # the caller's RNG is untouched
    assert isinstance(ensemble, TeacherEnsemble) and len(ensemble.members) == 3 and ensemble.fitted
    ct, xt = (
        torch.as_tensor(c[:40], dtype=torch.float32),
        torch.as_tensor(x[:40], dtype=torch.float32),
    )
    with torch.no_grad():
        member_scores = torch.stack([m.score(ct, xt) for m in ensemble.members])
        assert torch.allclose(ensemble.score(ct, xt), member_scores.mean(dim=0))
        # The starts differ (else an ensemble is one teacher three times) ...
        assert not torch.allclose(member_scores[0], member_scores[1])
        z = torch.randn(40, 16)
        assert torch.equal(ensemble.generate(ct, z), ensemble.members[0].generate(ct, z))
    assert set(ensemble.calibration) == {"real", "uninformed", "fake"}
    # ... and the same arguments give the same starts
    again = fit_teachers(c, x, **kwargs)
    with torch.no_grad():
        assert torch.equal(again.score(ct, xt), ensemble.score(ct, xt))

    loaded = load_teacher(ensemble.save(tmp_path / "ensemble.pt"))
    with torch.no_grad():
        assert torch.equal(loaded.score(ct, xt), ensemble.score(ct, xt))
    single = fit_teachers(c, x, n_steps=5, members=1, hidden=(32, 32))
    assert isinstance(single, ConditionalWGANGP)
    assert isinstance(load_teacher(single.save(tmp_path / "single.pt")), ConditionalWGANGP)
    save_module(AnalyticFK(ArmSpec.default(3)), tmp_path / "fk.pt")
    with pytest.raises(ValueError, match="not a teacher"):
        load_teacher(tmp_path / "fk.pt")


def test_an_ensemble_refuses_members_that_judge_different_isv():
    with pytest.raises(ValueError, match="one or more ConditionalWGANGP"):
        TeacherEnsemble([])
    with pytest.raises(ValueError, match="share condition_dim"):
        TeacherEnsemble([ConditionalWGANGP(5, 2), ConditionalWGANGP(4, 2)])
    with pytest.raises(ValueError, match="members must be"):
        fit_teachers(*toy_pairs(10), n_steps=5, members=0)


def test_averaged_critic_update_rule():
    teacher = ConditionalWGANGP(5, 2, hidden=(8, 8), critic_average=0.9)
    avg, live = teacher.averaged_critic[0].weight, teacher.critic[0].weight
    with torch.no_grad():
        avg.fill_(0.0)
        live.fill_(1.0)
    expected = 0.0
    for n in range(1, 40):
        teacher._update_averaged_critic()
        expected += (1.0 - min(0.9, (1 + n) / (10 + n))) * (1.0 - expected)
        assert torch.allclose(avg, torch.full_like(avg, expected))
    assert teacher.critic_updates.item() == 39
    assert 0.9 < expected < 1.0


def test_students_are_judged_by_the_averaged_critic():
    torch.manual_seed(0)
    c, x = toy_pairs(300)
    teacher = ConditionalWGANGP(5, 2, hidden=(16, 16), critic_average=0.5)
    teacher.fit(c, x, n_steps=2)
    assert teacher.critic_updates.item() == 2 * teacher.n_critic
    ct, xt = torch.as_tensor(c, dtype=torch.float32), torch.as_tensor(x, dtype=torch.float32)
    inputs = torch.cat([teacher.condition_norm(ct), teacher.isv_norm(xt)], dim=-1)
    with torch.no_grad():
        averaged, last = teacher.averaged_critic(inputs)[:, 0], teacher.critic(inputs)[:, 0]
        assert not torch.equal(averaged, last)
        assert torch.equal(teacher.critic_value(ct, xt), averaged)
        plain = ConditionalWGANGP(5, 2, hidden=(16, 16), critic_average=0.0)
        own = ("averaged", "critic_updates")
        plain.load_state_dict(
            {k: v for k, v in teacher.state_dict().items() if not k.startswith(own)}
        )
        assert plain.averaged_critic is None
        assert torch.equal(plain.critic_value(ct, xt), last)


def test_teacher_saved_before_critic_averaging_loads(tmp_path):
    c, x = toy_pairs(200)
    teacher = ConditionalWGANGP(5, 2, hidden=(16, 16), critic_average=0.0)
    teacher.fit(c, x, n_steps=2)
    path = teacher.save(tmp_path / "old.pt")
    payload = torch.load(path, weights_only=True)
    del payload["spec"]["config"]["critic_average"]  # the file format before the option
    torch.save(payload, path)
    loaded = ConditionalWGANGP.load(path)
    assert loaded.averaged_critic is None
    ct, xt = torch.as_tensor(c, dtype=torch.float32), torch.as_tensor(x, dtype=torch.float32)
    with torch.no_grad():
        assert torch.equal(loaded.score(ct, xt), teacher.score(ct, xt))


def test_damaged_teacher_file_raises(toy_teacher, tmp_path):
    path = toy_teacher.save(tmp_path / "teacher.pt")
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(ValueError, match="not a readable coachgan module file"):
        ConditionalWGANGP.load(path)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"condition_dim": 0}, "condition_dim must be an integer >= 1"),
        ({"sample_dim": 2.0}, "sample_dim must be an integer >= 1"),
        ({"latent_dim": -1}, "latent_dim must be an integer >= 1"),
        ({"hidden": (0,)}, r"hidden\[0\] must be an integer >= 1, got 0"),
        ({"hidden": (64, 1.5)}, r"hidden\[1\] must be an integer >= 1"),
        ({"hidden": 64}, "hidden must be a sequence of integers >= 1"),
        ({"gp_weight": -1.0}, "gp_weight must be >= 0"),
        ({"gp_weight": math.inf}, "gp_weight must be finite"),
        ({"learning_rate": 0.0}, "learning_rate must be > 0"),
        ({"learning_rate": math.nan}, "learning_rate must be finite"),
        ({"n_critic": 0}, "n_critic must be an integer >= 1"),
        ({"batch_size": 2.5}, "batch_size must be an integer >= 1"),
        ({"betas": (1.0, 0.9)}, r"betas\[0\] must be in \[0, 1\)"),
        ({"betas": (0.5, math.nan)}, r"betas\[1\] must be finite"),
        ({"betas": (0.5,)}, r"betas must be a pair of numbers in \[0, 1\)"),
        ({"guess_fraction": math.inf}, "guess_fraction must be finite"),
        ({"guess_fraction": 1.0}, r"guess_fraction must be in \[0, 1\)"),
        ({"critic_average": 1.0}, r"critic_average must be in \[0, 1\)"),
        ({"critic_average": math.nan}, "critic_average must be finite"),
        ({"isv_transform": "rebound"}, "isv_transform must be a torch module or None"),
    ],
)
def test_teacher_bad_arguments_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ConditionalWGANGP(**{"condition_dim": 5, "sample_dim": 2, **kwargs})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_steps": 0}, "n_steps must be an integer >= 1"),
        ({"n_steps": 1.5}, "n_steps must be an integer >= 1"),
        ({"log_every": 0}, "log_every must be an integer >= 1, got 0"),
        ({"callback": "print"}, "callback must be callable or None"),
        ({"generator": 0}, "generator must be a torch.Generator or None"),
    ],
)
def test_teacher_fit_bad_arguments_raise_before_training(kwargs, match):
    teacher = ConditionalWGANGP(5, 2, hidden=(8,))
    c, x = toy_pairs(20)
    with pytest.raises(ValueError, match=match):
        teacher.fit(c, x, **{"n_steps": 1, **kwargs})
    # Refused before the standardisers are fitted or a step is taken
    assert not teacher.fitted and teacher.history["step"] == []


def test_teacher_fit_rejects_wrong_shapes():
    teacher = ConditionalWGANGP(5, 2)
    with pytest.raises(ValueError, match="conditions"):
        teacher.fit(np.zeros((10, 4)), np.zeros((10, 2)), n_steps=1)
    with pytest.raises(ValueError, match="samples"):
        teacher.fit(np.zeros((10, 5)), np.zeros((9, 2)), n_steps=1)


@pytest.mark.parametrize("n_joints", [3, 4, 5, 6])
def test_analytic_fk_matches_the_simulator(n_joints):
    """The torch FK against the bat of the pymunk world, on random poses."""
    env = Tennis2DEnv(n_joints=n_joints, control="pose")
    fk = AnalyticFK(env.arm)
    rng = np.random.default_rng(n_joints)
    for q in env.arm.sample_poses(rng, 20):
        env.reset(seed=0, options={"joint_angles": q})
        body = env._links[-1]
        (bat,) = [s for s in body.shapes if s.radius == env.arm.tool_radius]
        a, b = body.local_to_world(bat.a), body.local_to_world(bat.b)
        simulated = (np.array(a) + np.array(b)) / 2
        torch_fk = fk(None, torch.as_tensor(q[None])).numpy()[0]
        assert np.abs(torch_fk - simulated).max() < 1e-5
        np.testing.assert_allclose(torch_fk, env.arm.tool_position(q), atol=1e-12)


def test_analytic_fk_takes_the_old_point_names():
    """Points named before the arm's tool had a name: deprecated in code, silent in files."""
    arm = ArmSpec.default(3)
    q = torch.as_tensor(arm.sample_poses(np.random.default_rng(0), 8))
    old_arm = {("bat" + k[4:] if k.startswith("tool_") else k): v for k, v in arm.to_dict().items()}
    for old, new in (("bat_center", "tool_center"), ("bat_tip", "tool_tip")):
        with pytest.warns(DeprecationWarning, match=f"point='{old}'.*deprecated.*'{new}'"):
            fk = AnalyticFK(arm, point=old)
        assert fk.point == new and fk.get_config()["point"] == new
        assert torch.equal(fk(None, q), AnalyticFK(arm, point=new)(None, q))
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            saved = AnalyticFK.from_config({"arm": old_arm, "point": old})
        assert saved.point == new and saved.arm == arm


def test_analytic_fk_is_differentiable():
    fk = AnalyticFK(ArmSpec.default(4))
    q = torch.zeros(1, 4, dtype=torch.float64, requires_grad=True)
    fk(None, q).sum().backward()
    assert q.grad is not None and torch.all(torch.isfinite(q.grad)) and q.grad.abs().sum() > 0
    assert list(fk.parameters()) == []


def test_learned_fk_fits_the_arm():
    fk = LearnedFK(ArmSpec.default(5))
    report = fk.fit(n_poses=10_000, n_steps=1500, seed=0)
    assert report["mean_error"] < 0.05  # metres, on held-out poses
    assert report["max_error"] >= report["p95_error"] >= report["mean_error"] > 0


def test_rebound_predictor_fits_recorded_contacts():
    # Contacts of a bat held still are a smooth function of (launch, bat position, bat angle).
    rng = np.random.default_rng(0)
    c = rng.uniform(0, 1, (600, 5))
    p = rng.uniform(0, 1, (600, 2))
    v = np.stack([-c[:, 2] + p[:, 0], c[:, 3] * p[:, 1]], axis=1)
    predictor = ReboundPredictor(hidden=(64, 64))
    report = predictor.fit(c, p, v, n_steps=1500, seed=0, miss_fraction=0.0)
    assert report["mean_error"] < 0.1 * report["mean_speed"]
    with pytest.raises(ValueError, match="at least 10 contacts"):
        predictor.fit(c[:5], p[:5], v[:5])


def flight_distances(c: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``(K, B)`` distances of each ball centre to bat centre ``p`` along its free flight,
    infinite once the ball has landed or left the court."""
    court = Court()
    paths = ball_paths(c, court, 750)
    r = court.ball_radius
    landed = np.logical_or.accumulate((paths[..., 1] < r) | (paths[..., 0] > court.width - r))
    return np.where(landed, np.inf, np.linalg.norm(paths - p, axis=-1))


def test_free_flight_misses_keep_clear_of_the_ball():
    rng = np.random.default_rng(0)
    conditions = LaunchRanges().sample(rng, 50)
    positions = rng.uniform([1.0, 0.3], [2.5, 1.6], (50, 2))
    c, p, v = free_flight_misses(conditions, positions, rng, 200)
    assert len(c) == len(p) == len(v) > 100
    court = Court()
    distance = flight_distances(c, p)
    assert distance.min() > 0.2
    # The label is the ball's own velocity at its closest approach: vx unchanged, vy falling.
    k = distance.argmin(axis=0)
    np.testing.assert_allclose(v[:, 0], c[:, 2])
    np.testing.assert_allclose(v[:, 1], c[:, 3] - court.gravity * (k + 1) * court.substep_dt)


def test_near_misses_pass_beside_the_ball_untouched():
    rng = np.random.default_rng(0)
    arm, court = ArmSpec.default(4), Court()
    launches = LaunchRanges().sample(rng, 60)
    poses, found = find_intercepting_poses(arm, launches, rng)
    c, p, v = near_misses(arm, launches[found], poses[found], rng, 400)
    assert 40 < len(c) < 400 and p.shape == v.shape == (len(c), 2)
    distance = flight_distances(c, p)
    # Closer to the flight than far misses may go, yet never touching the bat
    closest = distance.min(axis=0)
    assert np.mean(closest < 0.2) > 0.25
    assert closest.min() > arm.tool_radius + court.ball_radius
    k = distance.argmin(axis=0)
    np.testing.assert_allclose(v[:, 0], c[:, 2])
    np.testing.assert_allclose(v[:, 1], c[:, 3] - court.gravity * (k + 1) * court.substep_dt)


def test_rebound_predictor_learns_given_misses():
    # Contacts bounce the ball back; misses leave it going: a predictor fitted with the misses
    # answers their velocity where one fitted on contacts alone extrapolates a rebound.
    rng = np.random.default_rng(0)
    c = rng.uniform(0, 1, (1200, 5))
    p = rng.uniform(0, 1, (1200, 2))
    rebound = np.stack([-c[:, 2], c[:, 3]], axis=1)
    miss = p[:, 0] > 0.7
    contacts = (c[~miss], p[~miss], rebound[~miss])
    misses = (c[miss], p[miss], c[miss, 2:4])
    errors = {}
    for name, extra in (("contacts only", None), ("with misses", misses)):
        torch.manual_seed(0)
        predictor = ReboundPredictor(hidden=(64, 64))
        predictor.fit(*contacts, n_steps=1500, seed=0, miss_fraction=0.0, misses=extra)
        with torch.no_grad():
            guess = predictor(torch.as_tensor(misses[0]), torch.as_tensor(misses[1])).numpy()
        errors[name] = np.linalg.norm(guess - misses[2], axis=1).mean()
    assert errors["with misses"] < 0.25 * errors["contacts only"]
    with pytest.raises(ValueError, match="misses must be"):
        predictor.fit(*contacts, n_steps=10, misses=(c[:5], p[:4], rebound[:5]))


def test_rebound_ensemble_answers_its_members_mean():
    members = [ReboundPredictor(hidden=(8,)) for _ in range(3)]
    c, p = torch.rand(6, 5), torch.rand(6, 2)
    with torch.no_grad():
        expected = sum(m(c, p) for m in members) / 3
        assert torch.allclose(ReboundEnsemble(members)(c, p), expected)
    for bad in ([], [AnalyticFK(ArmSpec.default(3))]):
        with pytest.raises(ValueError, match="members must be one or more ReboundPredictors"):
            ReboundEnsemble(bad)
    with pytest.raises(ValueError, match="members must share one condition_dim"):
        ReboundEnsemble([ReboundPredictor(condition_dim=5), ReboundPredictor(condition_dim=4)])


def test_module_specs_rebuild_every_isv_map(tmp_path):
    arm = ArmSpec.default(3)
    q = torch.as_tensor(arm.sample_poses(np.random.default_rng(0), 7), dtype=torch.float32)
    c = torch.rand(7, 5)
    for rebound in (
        ReboundPredictor(hidden=(16,)),
        ReboundEnsemble([ReboundPredictor(hidden=(16,)), ReboundPredictor(hidden=(8,))]),
    ):
        chain = ISVChain(LearnedFK(arm, hidden=(16,)), rebound)
        loaded = load_module(save_module(chain, tmp_path / "chain.pt"))
        with torch.no_grad():
            assert torch.equal(loaded(c, q), chain(c, q))
    assert isinstance(build_module(module_spec(AnalyticFK(arm))), AnalyticFK)
    with pytest.raises(ValueError, match="refusing"):
        build_module({"class": "os:system", "config": {}})
