import copy
import io
import json
import math
import warnings
from collections import defaultdict

import gymnasium as gym
import numpy as np
import pytest
import torch
from helpers import rewrite_zip_member
from stable_baselines3.common.buffers import NStepReplayBuffer, ReplayBuffer
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.noise import NormalActionNoise

import coachgan_envs  # noqa: F401  (registers Tennis2D-v0)
from coachgan_sb3.coachgan import CoachGANStudent
from coachgan_sb3.mbddpg import ModelBasedDDPG
from coachgan_sb3.mbddpg.buffers import ValueNStepReplayBuffer, ValueReplaySamples

TINY = dict(net_arch=[32, 32], model_net_arch=[32, 32])
# With the adversarial stream on (off by default), so that every model network is built
FAST = dict(
    learning_starts=100,
    batch_size=32,
    model_warmup_steps=20,
    adversarial_weight=0.1,
    policy_kwargs=TINY,
)


@pytest.fixture(autouse=True)
def one_torch_thread():
    # Tiny networks: extra threads only add overhead on a shared machine
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def make_model(env="Pendulum-v1", **kwargs) -> ModelBasedDDPG:
    return ModelBasedDDPG("MlpPolicy", env, **{**FAST, "seed": 0, **kwargs})


def params(module: torch.nn.Module) -> dict[str, torch.Tensor]:
    """A copy of the trainable parameters (not the buffers, e.g. the normaliser's)."""
    return {k: v.detach().clone() for k, v in module.named_parameters()}


def same(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("adversarial_weight", [0.0, 0.1])
def test_pendulum_run_trains_every_network(adversarial_weight):
    model = make_model(adversarial_weight=adversarial_weight)
    before = {name: params(getattr(model, name)) for name in ("actor", "critic", "dynamics")}
    model.learn(150)
    assert model.num_timesteps == 150
    for name, weights in before.items():
        assert not same(weights, params(getattr(model, name))), f"{name} was not trained"
    logged = model.logger.name_to_value
    for key in ("critic_loss", "actor_loss", "dynamics_loss", "reward_model_loss"):
        assert np.isfinite(logged[f"train/{key}"]), key
    # Warm-up model updates come on top of the one per gradient step
    assert model._n_model_updates == model._n_updates + 20


def test_tennis_vec_env_with_action_noise():
    env = make_vec_env("Tennis2D-v0", n_envs=2, seed=0, env_kwargs={"control": "velocity"})
    noise = NormalActionNoise(np.zeros(4), 0.1 * np.ones(4))
    model = make_model(env, action_noise=noise)
    assert model.observation_space.shape == (21,) and model.action_space.shape == (4,)
    model.learn(200)
    # 2 envs: 200 steps are 100 rows of 2 transitions
    assert model.replay_buffer.n_envs == 2 and model.replay_buffer.pos == 100
    actions, _ = model.predict(env.reset())
    assert actions.shape == (2, 4) and np.all(np.abs(actions) <= 1)
    assert np.isfinite(model.logger.name_to_value["train/actor_loss"])


def test_environment_model_fits_dynamics():
    model = make_model(model_warmup_steps=200)
    model.learn(120)
    buffer = model.replay_buffer
    obs = torch.as_tensor(buffer.observations[: buffer.pos, 0])
    next_obs = torch.as_tensor(buffer.next_observations[: buffer.pos, 0])
    actions = torch.as_tensor(buffer.actions[: buffer.pos, 0])
    with torch.no_grad():
        predicted = model.dynamics.predict_next_obs(obs, actions)
    # Much better than predicting "no change"
    assert ((predicted - next_obs) ** 2).mean() < 0.1 * ((obs - next_obs) ** 2).mean()


def test_normalisation_follows_replay_buffer():
    model = make_model(learning_starts=200)
    model.learn(201)  # one train() call, once the 201st transition is stored
    buffer = model.replay_buffer
    obs = buffer.observations[: buffer.pos, 0]
    delta = buffer.next_observations[: buffer.pos, 0] - obs
    np.testing.assert_allclose(model._obs_rms.mean, obs.mean(0), atol=1e-4)
    np.testing.assert_allclose(model._delta_rms.var, delta.var(0), rtol=1e-3, atol=1e-6)
    # train() set the normaliser (read by G, r, D_m, L, V and V_target) from these statistics
    normalizer = model.normalizer
    np.testing.assert_allclose(normalizer.obs.mean.numpy(), obs.mean(0), atol=1e-4)
    np.testing.assert_allclose(normalizer.obs.std.numpy(), obs.std(0), rtol=1e-3, atol=1e-4)
    np.testing.assert_allclose(normalizer.delta.mean.numpy(), delta.mean(0), atol=1e-4)
    np.testing.assert_allclose(normalizer.delta.std.numpy(), delta.std(0), rtol=1e-3, atol=1e-4)
    x = torch.as_tensor(obs[:8])
    with torch.no_grad():
        expected = model.critic.v_net((x - x.new_tensor(obs.mean(0))) / x.new_tensor(obs.std(0)))
        np.testing.assert_allclose(model.critic(x).numpy(), expected.numpy(), rtol=1e-3, atol=1e-4)


def test_one_normalizer_is_read_by_every_model_network(tmp_path):
    model = make_model(
        demonstrations=np.zeros((10, 3), dtype=np.float32), normalize_actor_input=True
    )
    model.learn(150)
    normalizer = model.normalizer
    for holder in (model.policy, model.actor, model.critic, model.critic_target, model.dynamics):
        assert holder.normalizer is normalizer
    # Buffers only: polyak_update (over parameters) never averages it into V_target
    assert not list(normalizer.parameters())

    data = model.replay_buffer.sample(16)
    obs, actions, next_obs = data.observations, data.actions, data.next_observations

    def outputs() -> dict[str, torch.Tensor]:
        with torch.no_grad():
            return {
                "pi": model.actor(obs),
                "G": model.dynamics(obs, actions),
                "r": model.reward_model(model.dynamics.inputs(obs, actions)),
                "V": model.critic(obs),
                "V_target": model.critic_target(obs),
                "L": model.training_rewards(obs, next_obs, data.rewards),
            }

    before = outputs()
    normalizer.obs.mean += 0.5
    after = outputs()
    for name in before:
        assert not torch.allclose(before[name], after[name]), f"{name} ignores the normaliser"

    model.save(tmp_path / "model.zip")
    loaded = ModelBasedDDPG.load(tmp_path / "model.zip")
    holders = (loaded.policy, loaded.actor, loaded.critic, loaded.critic_target, loaded.dynamics)
    for holder in holders:
        assert holder.normalizer is loaded.normalizer
    for name, buffer in normalizer.state_dict().items():
        torch.testing.assert_close(loaded.normalizer.state_dict()[name], buffer, rtol=0, atol=0)


@pytest.mark.parametrize("normalize_actor_input", [True, False])
def test_the_actor_does_not_depend_on_the_observations_units(normalize_actor_input):
    """Observations in other units and with an offset (3 x + 10), with the statistics that the
    replay buffer would then give, leave the actions as they were: the actor reads them
    normalised. Raw, it acts otherwise."""
    model = make_model(normalize_actor_input=normalize_actor_input)
    model.learn(150)
    obs = np.random.default_rng(0).uniform(-1.0, 1.0, (64, 3)).astype(np.float32)
    before = model.predict(obs)[0]
    with torch.no_grad():
        model.normalizer.obs.mean.mul_(3.0).add_(10.0)
        model.normalizer.obs.std.mul_(3.0)
    after = model.predict(3.0 * obs + 10.0)[0]
    if normalize_actor_input:
        np.testing.assert_allclose(after, before, atol=1e-5)
    else:
        assert np.abs(after - before).max() > 0.1


class OffsetObservationEnv(gym.Env):
    """A point x in [-10, 10] moved by 0.3 (a - 1) per step, a in [0, 2], rewarded -(x - 1)^2,
    with a second observation that is always 5: an offset that a raw-observation actor reads
    as a large constant input."""

    def __init__(self):
        self.observation_space = gym.spaces.Box(-10.0, 10.0, (2,), np.float32)
        self.action_space = gym.spaces.Box(0.0, 2.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.steps = self.np_random.uniform(-2.0, 2.0), 0
        return np.array([self.x, 5.0], np.float32), {}

    def step(self, action):
        self.x = float(np.clip(self.x + 0.3 * (action[0] - 1.0), -10.0, 10.0))
        self.steps += 1
        obs = np.array([self.x, 5.0], np.float32)
        return obs, -((self.x - 1.0) ** 2), False, self.steps == 30, {}


def test_an_observation_offset_does_not_pin_the_actor_to_a_bound():
    """The defaults but the step budget and the actor's normalised observations: on raw ones
    (the default) the offset drove the actor to the bound a = 2 for good on this seed and on
    seed 2 (x ran to the wall at 10); normalised, the actor brings x to its target 1 on seeds
    0-3."""
    env = OffsetObservationEnv()
    model = ModelBasedDDPG(
        "MlpPolicy", env, learning_starts=100, normalize_actor_input=True, seed=0
    )
    model.learn(1500)
    obs, _ = env.reset(seed=100)
    for _ in range(30):
        obs, *_ = env.step(model.predict(obs)[0])
    assert abs(env.x - 1.0) < 0.3


def test_actor_step_leaves_the_model_unchanged():
    # No model updates in train(): only the critic and the actor may change
    model = make_model(model_warmup_steps=0, model_train_freq=10_000)
    model.learn(100)  # fills the buffer, no gradient step yet
    frozen = {name: params(getattr(model, name)) for name in ("dynamics", "reward_model")}
    frozen["transition_critic"] = params(model.transition_critic)
    actor = params(model.actor)
    model.train(gradient_steps=3, batch_size=32)
    for name, weights in frozen.items():
        assert same(weights, params(getattr(model, name))), f"{name} changed"
    assert not same(actor, params(model.actor))
    assert all(p.requires_grad for p in model.policy.parameters())


class BestAtTheBoundEnv(gym.Env):
    """Random observations, reward = the action: the best action is the bound, so the model's
    gradient pushes the actor's pre-tanh output outwards for as long as it learns."""

    def __init__(self):
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self.observation_space.seed(seed)
        self.steps = 0
        return self.observation_space.sample(), {}

    def step(self, action):
        self.steps += 1
        return self.observation_space.sample(), float(action[0]), False, self.steps == 50, {}


def pre_tanh_on_buffer(model: ModelBasedDDPG) -> torch.Tensor:
    obs = torch.as_tensor(model.replay_buffer.observations[: model.replay_buffer.size(), 0])
    with torch.no_grad():
        return model._actor_pre_tanh(obs)


def test_saturation_penalty_holds_the_actor_at_the_knee():
    """Without the penalty the actor's pre-tanh output grows past tanh's knee, where its
    gradient vanishes; with it the output stays near the bound (2.5) and the action near the
    best one; the log says how much of the batch is past it."""

    def trained(weight: float) -> ModelBasedDDPG:
        model = make_model(BestAtTheBoundEnv(), saturation_penalty=weight)
        model.learn(500)
        return model

    free, held = trained(0.0), trained(1.0)
    assert pre_tanh_on_buffer(free).max() > 4.0
    assert free.logger.name_to_value["train/actor_saturated"] > 0.5
    u = pre_tanh_on_buffer(held)
    assert 2.0 < u.min() and u.max() < 3.0


def test_saturation_penalty_is_zero_inside_the_bound():
    """Where the actor stays inside the bound the penalty changes no weight, bit for bit."""

    def trained(weight: float) -> dict[str, torch.Tensor]:
        model = make_model(saturation_penalty=weight)
        with torch.no_grad():
            model.actor.mu[-2].weight.mul_(0.01)
        model.learn(150)
        assert model.logger.name_to_value["train/actor_saturated"] == 0.0
        return {k: v.clone() for k, v in model.policy.state_dict().items()}

    assert same(trained(0.0), trained(10.0))


def test_actor_gradient_flows_through_the_model():
    model = make_model()
    model.learn(120)
    obs = torch.as_tensor(model.replay_buffer.observations[:32, 0])
    actions = torch.zeros(32, 1, requires_grad=True)
    model.model_return(obs, actions).sum().backward()
    assert actions.grad is not None and actions.grad.abs().sum() > 0


def value_targets(model: ModelBasedDDPG, replay_data) -> torch.Tensor:
    """V's targets on ``replay_data``, the model's step from the actor's actions as in ``train``."""
    obs = replay_data.observations
    with torch.no_grad():
        own_step = model._model_step(obs, model.actor(obs))
    return model._value_targets(replay_data, *own_step, defaultdict(list))


@torch.no_grad()
def targets_by_hand(model: ModelBasedDDPG, replay_data, correction: bool = True) -> torch.Tensor:
    """r + gamma (1 - done) V_target(s') (n-step samples: their return and bootstrap), with
    ``correction`` + Q(s, pi(s)) - Q(s, a), the model's Q(s, a) = r(s, a) + gamma (1 - p_T)
    V_target(G(s, a)) (n-step samples: + gamma^k the same at each later step summed);
    V_target's first network."""
    obs, critic_target = replay_data.observations, model.critic_target
    if isinstance(replay_data, ValueReplaySamples):
        targets = replay_data.value_rewards + replay_data.value_discounts * (
            1 - replay_data.value_dones
        ) * critic_target(replay_data.value_next_observations)
    else:
        targets = replay_data.rewards + model.gamma * (1 - replay_data.dones) * critic_target(
            replay_data.next_observations
        )
    if correction:
        targets += model.model_return(obs, model.actor(obs), critic_target)
        targets -= model.model_return(obs, replay_data.actions, critic_target)
        if isinstance(replay_data, ValueReplaySamples):  # and at each later step summed
            for k, weights in enumerate(replay_data.value_weights.T):
                s_k, a_k = replay_data.value_observations[:, k], replay_data.value_actions[:, k]
                later = model.model_return(s_k, model.actor(s_k), critic_target)
                later -= model.model_return(s_k, a_k, critic_target)
                targets += weights[:, None] * later
    return targets


def test_policy_correction_prices_the_actors_action_with_the_model():
    model = make_model()  # the default
    model.learn(150)
    assert np.isfinite(model.logger.name_to_value["train/policy_correction"])
    replay_data = model._sample(64)
    plain = copy.deepcopy(model)
    plain.policy_correction = False
    # Without the option the critic's target is the real transition's alone
    uncorrected = targets_by_hand(model, replay_data, correction=False)
    torch.testing.assert_close(value_targets(plain, replay_data), uncorrected)
    expected = targets_by_hand(model, replay_data)
    torch.testing.assert_close(value_targets(model, replay_data), expected)
    assert (expected - uncorrected).abs().mean() > 1e-3
    # Nothing to correct where the buffer holds the actor's own action
    with torch.no_grad():
        own_replay = replay_data._replace(actions=model.actor(replay_data.observations))
    torch.testing.assert_close(value_targets(model, own_replay), value_targets(plain, own_replay))


@torch.no_grad()
def shift_values(network: torch.nn.Sequential, offset: float) -> None:
    """Add ``offset`` to a value network's output (its last layer's bias)."""
    network[-1].bias.add_(offset)


def test_twin_critics_train_both_and_take_the_smaller_target():
    model = make_model(n_critics=2)
    before = [params(net) for net in (model.critic.v_net, model.critic.twin_nets[0])]
    model.learn(150)
    assert model.policy.n_critics == 2 and len(model.critic_target.twin_nets) == 1
    for net, initial in zip((model.critic.v_net, model.critic.twin_nets[0]), before, strict=True):
        assert not same(params(net), initial)
    replay_data = model._sample(64)
    obs, critic_target = replay_data.observations, model.critic_target
    assert critic_target.all_values(obs).shape == (64, 2)
    # The second V_target far above the first: the targets are the first's alone (forward)
    shift_values(critic_target.twin_nets[0], 1e4)
    first = targets_by_hand(model, replay_data)
    torch.testing.assert_close(value_targets(model, replay_data), first)
    # Far below: the second sets them (gamma 1e4 lower; the correction's differences cancel it)
    shift_values(critic_target.twin_nets[0], -2e4)
    assert (value_targets(model, replay_data) < first - 9e3).all()
    # The actor follows the first network
    torch.testing.assert_close(model.critic(obs), model.critic.all_values(obs)[:, :1])


def test_n_step_targets_sum_the_real_rewards():
    model = make_model("InvertedPendulum-v5", n_steps=3)  # short episodes: terminations in n
    assert type(model.replay_buffer) is ValueNStepReplayBuffer
    assert make_model().replay_buffer.__class__ is ReplayBuffer  # n_steps=1: SB3's own
    # A buffer class passed in sums the algorithm's n_steps (here 1: the one-step targets)
    passed = make_model(replay_buffer_class=ValueNStepReplayBuffer, gamma=0.9).replay_buffer
    assert (passed.n_steps, passed.gamma) == (1, 0.9)
    model.learn(300)
    replay_data = model._sample(256)
    assert isinstance(replay_data, ValueReplaySamples)
    assert replay_data.value_next_observations.dtype == torch.float32
    torch.testing.assert_close(
        value_targets(model, replay_data), targets_by_hand(model, replay_data)
    )
    # InvertedPendulum-v5 pays 1 a step, 0 for the fall: k rewards summed give 1 + gamma + ...
    # + gamma^(k - 1), less the last where the pendulum fell; three, or fewer before a fall
    summed = (torch.log(replay_data.value_discounts) / math.log(model.gamma)).round()
    fell = replay_data.value_dones
    torch.testing.assert_close(
        replay_data.value_rewards,
        (1 - model.gamma**summed) / (1 - model.gamma) - fell * model.gamma ** (summed - 1),
    )
    assert set(summed.flatten().tolist()) == {1.0, 2.0, 3.0}
    assert fell.any() and (fell[summed == 3] == 0).any()
    # The later steps' corrections count: without them the targets differ
    first_only = replay_data._replace(value_weights=torch.zeros_like(replay_data.value_weights))
    later = value_targets(model, replay_data) - value_targets(model, first_only)
    assert (later[summed > 1].abs() > 1e-4).float().mean() > 0.5
    torch.testing.assert_close(later[summed == 1], torch.zeros_like(later[summed == 1]))
    # Nothing to correct where the buffer holds the actor's own actions at every step
    with torch.no_grad():
        own_replay = replay_data._replace(
            actions=model.actor(replay_data.observations),
            value_actions=model.actor(replay_data.value_observations.flatten(0, 1)).view(
                replay_data.value_actions.shape
            ),
        )
    plain = copy.deepcopy(model)
    plain.policy_correction = False
    torch.testing.assert_close(value_targets(model, own_replay), value_targets(plain, own_replay))


def test_adversarial_weight_zero_builds_no_transition_critic():
    model = make_model(adversarial_weight=0.0)
    model.learn(150)
    assert model.transition_critic is None
    assert not any(k.startswith("transition_critic") for k in model.policy.state_dict())
    assert "transition_critic.optimizer" not in model._get_torch_save_params()[0]
    assert not any("transition" in key for key in model.logger.name_to_value)
    assert "train/dynamics_adversarial_loss" not in model.logger.name_to_value


def test_adversarial_stream_trains_transition_critic():
    model = make_model(adversarial_weight=0.5, transition_critic_steps=3)
    before = params(model.transition_critic)
    model.learn(150)
    assert not same(before, params(model.transition_critic))
    logged = model.logger.name_to_value
    assert np.isfinite(logged["train/transition_wasserstein"])
    assert np.isfinite(logged["train/dynamics_adversarial_loss"])


def test_save_load_round_trip(tmp_path):
    model = make_model(demonstrations=np.zeros((10, 3), dtype=np.float32))
    model.learn(150)
    model.save(tmp_path / "model.zip")
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    env = make_vec_env("Pendulum-v1", n_envs=1, seed=1)
    loaded = ModelBasedDDPG.load(tmp_path / "model.zip", env=env)

    assert same(model.policy.state_dict(), loaded.policy.state_dict())
    for name in ("actor", "critic", "dynamics", "reward_model", "transition_critic"):
        saved = getattr(model, name).optimizer.state_dict()["state"]
        restored = getattr(loaded, name).optimizer.state_dict()["state"]
        assert all(torch.equal(saved[k]["exp_avg"], restored[k]["exp_avg"]) for k in saved), name
    observations = np.stack([env.observation_space.sample() for _ in range(8)])
    np.testing.assert_array_equal(model.predict(observations)[0], loaded.predict(observations)[0])
    np.testing.assert_array_equal(model.demonstrations, loaded.demonstrations)
    assert loaded._n_model_updates == model._n_model_updates
    # The termination head (the default) comes back with its weights
    assert loaded.termination_model and loaded.reward_model.termination_head
    obs = torch.as_tensor(observations)
    actions = torch.as_tensor(model.predict(observations)[0])
    with torch.no_grad():
        torch.testing.assert_close(
            loaded.termination_probability(obs, actions),
            model.termination_probability(obs, actions),
            rtol=0,
            atol=0,
        )

    loaded.load_replay_buffer(tmp_path / "buffer.pkl")
    assert loaded.replay_buffer.size() == model.replay_buffer.size() == 150
    np.testing.assert_allclose(loaded._obs_rms.mean, model._obs_rms.mean, rtol=1e-6)
    updates = loaded._n_updates
    loaded.learn(50, reset_num_timesteps=False)
    assert loaded.num_timesteps == 200 and loaded._n_updates == updates + 50


def test_files_saved_before_the_shared_normalizer_load(tmp_path):
    """A zip whose policy holds the statistics per network (G, V, V_target each a copy) loads
    into the one normaliser and predicts the same."""
    model = make_model()
    model.learn(150)
    path = tmp_path / "model.zip"
    model.save(path)

    def per_network_statistics(content: bytes) -> bytes:
        state = torch.load(io.BytesIO(content), weights_only=True)
        stats = {k: state.pop(f"normalizer.{k}") for k in ("obs.mean", "obs.std")}
        deltas = {k: state.pop(f"normalizer.{k}") for k in ("delta.mean", "delta.std")}
        for key in [k for k in state if ".normalizer." in k]:
            del state[key]
        for net in ("critic", "critic_target", "dynamics"):
            state[f"{net}.obs_mean"], state[f"{net}.obs_std"] = stats.values()
        state["dynamics.delta_mean"], state["dynamics.delta_std"] = deltas.values()
        buffer = io.BytesIO()
        torch.save(state, buffer)
        return buffer.getvalue()

    old = rewrite_zip_member(path, tmp_path / "old.zip", "policy.pth", per_network_statistics)
    loaded = ModelBasedDDPG.load(old)
    assert same(model.policy.state_dict(), loaded.policy.state_dict())
    observations = np.stack([loaded.observation_space.sample() for _ in range(8)])
    np.testing.assert_array_equal(model.predict(observations)[0], loaded.predict(observations)[0])


def saved_without(path, tmp_path, *keys: str):
    """A copy of the model file ``path`` whose SB3 ``data`` member lacks ``keys`` (top-level
    names, or ``policy_kwargs/NAME``): the file a version before those settings wrote."""

    def without_keys(content: bytes) -> bytes:
        data = json.loads(content)
        for key in keys:
            *parents, name = key.split("/")
            node = data
            for parent in parents:
                node = node[parent]
            del node[name]
        return json.dumps(data).encode()

    return rewrite_zip_member(path, tmp_path / "old.zip", "data", without_keys)


def test_files_saved_before_the_termination_model_load(tmp_path):
    model = make_model(termination_model=False)
    model.learn(150)
    model.save(tmp_path / "model.zip")
    old = saved_without(
        tmp_path / "model.zip", tmp_path, "termination_model", "policy_kwargs/use_termination_model"
    )
    env = make_vec_env("Pendulum-v1", n_envs=1, seed=1)
    loaded = ModelBasedDDPG.load(old, env=env)
    # Built as it was saved: no termination head, and the model's return as it was
    assert not loaded.termination_model and not loaded.reward_model.termination_head
    assert same(model.policy.state_dict(), loaded.policy.state_dict())
    observations = np.stack([env.observation_space.sample() for _ in range(8)])
    np.testing.assert_array_equal(model.predict(observations)[0], loaded.predict(observations)[0])
    loaded.learn(120)
    assert "train/termination_loss" not in loaded.logger.name_to_value


def test_files_saved_before_the_actor_could_read_normalised_observations_load(tmp_path):
    model = make_model()
    model.learn(150)
    model.save(tmp_path / "model.zip")
    old = saved_without(tmp_path / "model.zip", tmp_path, "policy_kwargs/normalize_actor_input")
    loaded = ModelBasedDDPG.load(old)
    # Built as it was saved: the actor on raw observations
    assert not loaded.normalize_actor_input and not hasattr(loaded.actor, "normalizer")
    assert same(model.policy.state_dict(), loaded.policy.state_dict())
    observations = np.stack([loaded.observation_space.sample() for _ in range(8)])
    np.testing.assert_array_equal(model.predict(observations)[0], loaded.predict(observations)[0])


def test_twin_critics_are_saved_and_files_saved_before_them_load(tmp_path):
    twin = make_model(n_critics=2)
    twin.learn(150)
    twin.save(tmp_path / "twin.zip")
    loaded = ModelBasedDDPG.load(tmp_path / "twin.zip")
    assert loaded.n_critics == 2 and same(twin.policy.state_dict(), loaded.policy.state_dict())

    model = make_model()
    model.save(tmp_path / "model.zip")
    loaded = ModelBasedDDPG.load(
        saved_without(tmp_path / "model.zip", tmp_path, "policy_kwargs/n_critics")
    )
    assert loaded.n_critics == 1 and len(loaded.critic.twin_nets) == 0
    assert same(model.policy.state_dict(), loaded.policy.state_dict())


def test_n_step_models_are_saved_with_their_buffer(tmp_path):
    model = make_model(n_steps=4)
    model.learn(150)
    model.save(tmp_path / "model.zip")
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # SB3 warns of n_steps beside a custom buffer class
        loaded = ModelBasedDDPG.load(tmp_path / "model.zip", env=make_vec_env("Pendulum-v1"))
    assert loaded.n_steps == 4 and type(loaded.replay_buffer) is ValueNStepReplayBuffer
    assert loaded.replay_buffer.n_steps == 4 and loaded.replay_buffer.gamma == model.gamma
    loaded.load_replay_buffer(tmp_path / "buffer.pkl")
    np.random.seed(0)  # noqa: NPY002  (SB3 buffers draw from the global generator)
    expected = model._sample(16)
    np.random.seed(0)  # noqa: NPY002
    for name, value in loaded._sample(16)._asdict().items():
        torch.testing.assert_close(value, getattr(expected, name), msg=name)


def test_same_seed_same_weights():
    def trained(seed: int) -> dict[str, torch.Tensor]:
        noise = NormalActionNoise(np.zeros(1), 0.1 * np.ones(1))
        model = make_model(seed=seed, action_noise=noise)
        model.learn(150)
        return {k: v.clone() for k, v in model.policy.state_dict().items()}

    first = trained(0)  # every parameter and buffer (the normaliser's too)
    assert same(first, trained(0))
    assert not same(first, trained(1))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"learning_rate": -1e-3}, "learning_rate must be > 0"),
        ({"learning_rate": math.inf}, "learning_rate must be finite"),
        ({"learning_rate": lambda progress: math.nan}, r"learning_rate\(1.0\) must be finite"),
        ({"model_learning_rate": 0.0}, "model_learning_rate must be > 0"),
        ({"model_learning_rate": math.inf}, "model_learning_rate must be finite"),
        ({"adversarial_weight": -1.0}, "adversarial_weight must be >= 0"),
        ({"adversarial_weight": math.inf}, "adversarial_weight must be finite"),
        ({"gradient_penalty_weight": math.inf}, "gradient_penalty_weight must be finite"),
        ({"saturation_penalty": -1.0}, "saturation_penalty must be >= 0"),
        ({"saturation_penalty": math.nan}, "saturation_penalty must be finite"),
        ({"model_warmup_steps": math.inf}, "model_warmup_steps must be an integer >= 0"),
        ({"model_warmup_steps": -1}, "model_warmup_steps must be an integer >= 0"),
        ({"batch_size": 2.5}, "batch_size must be an integer >= 1"),
        ({"transition_critic_steps": 1.5}, "transition_critic_steps must be an integer >= 1"),
        ({"model_train_freq": math.inf}, "model_train_freq must be an integer >= 1"),
        ({"buffer_size": 1e6}, "buffer_size must be an integer >= 1"),
        ({"learning_starts": -1}, "learning_starts must be an integer >= 0"),
        ({"tau": 0.0}, "tau must be > 0"),
        ({"tau": 1.5}, "tau must be <= 1"),
        ({"gamma": math.nan}, "gamma must be finite"),
        ({"gamma": 1.5}, "gamma must be <= 1"),
        ({"train_freq": 0}, "train_freq must be an integer >= 1"),
        ({"train_freq": (2.5, "step")}, "train_freq must be an integer >= 1"),
        ({"train_freq": (1, "minute")}, "train_freq's unit must be 'step' or 'episode'"),
        ({"gradient_steps": 0}, r"gradient_steps must be an integer >= 1 \(or -1"),
        ({"gradient_steps": 1.5}, r"gradient_steps must be an integer >= 1 \(or -1"),
        ({"stats_window_size": 0}, "stats_window_size must be an integer >= 1"),
        ({"verbose": -1}, "verbose must be an integer >= 0"),
        ({"seed": -1}, r"seed must be an integer in \[0, 4294967295\]"),
        ({"policy_correction": "yes"}, "policy_correction must be True or False"),
        ({"n_critics": 0}, "n_critics must be an integer >= 1"),
        ({"n_steps": 0}, "n_steps must be an integer >= 1"),
        ({"replay_buffer_class": NStepReplayBuffer}, "must not be an NStepReplayBuffer.*n_steps"),
        (
            {"n_steps": 3, "replay_buffer_class": ReplayBuffer},
            "n_steps > 1 needs replay_buffer_class None or a ValueNStepReplayBuffer, got Repl",
        ),
        ({"n_steps": 3, "optimize_memory_usage": True}, "needs optimize_memory_usage=False"),
        (
            {"n_steps": 3, "demonstrations": np.zeros((10, 3))},
            r"n_steps > 1 needs demonstrations=None",
        ),
        ({"termination_model": 1}, "termination_model must be True or False, got 1"),
        ({"normalize_actor_input": None}, "normalize_actor_input must be True or False"),
        ({"demo_reward": "multiply"}, "demo_reward must be one of"),
        ({"demo_reward_form": "ratio"}, r"demo_reward_form must be one of \('difference'"),
        ({"demo_train_freq": 0}, "demo_train_freq must be an integer >= 1"),
        ({"demonstrations": np.zeros((10, 4))}, r"demonstrations.*\(n, 3\).*\(10, 4\)"),
        ({"demonstrations": np.zeros(3)}, r"demonstrations.*\(n, 3\)"),
        (
            {"policy_kwargs": {"net_arch": {"pi": [32], "qf": [64]}}},
            r"net_arch as a dict must have the keys 'pi' \(the actor\) and 'vf'.*\['pi', 'qf'\]",
        ),
        ({"policy_kwargs": {"net_arch": [32, 0]}}, r"net_arch\[1\] must be an integer >= 1"),
        (
            {"policy_kwargs": {"net_arch": {"pi": [32], "vf": [0]}}},
            r"net_arch\['vf'\]\[0\] must be an integer >= 1",
        ),
        ({"policy_kwargs": {"model_net_arch": [0]}}, r"model_net_arch\[0\] must be an integer"),
    ],
)
def test_bad_arguments_are_refused_at_construction(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_model(**kwargs)


def test_schedules_and_sb3_argument_forms_are_accepted():
    model = make_model(
        learning_rate=lambda progress: 1e-3 * progress,
        train_freq=(1, "episode"),
        gradient_steps=-1,
        buffer_size=np.int64(1000),
        seed=None,
    )
    assert model.lr_schedule(1.0) == pytest.approx(1e-3)
    assert model.train_freq.frequency == 1 and model.train_freq.unit.value == "episode"


def test_bad_arguments():
    with pytest.raises(ValueError, match=r"action space.*Discrete"):
        make_model("CartPole-v1")


def test_a_goal_env_gets_the_way_to_flatten_it():
    env = gym.make("PlanarReacherGoal-v0")
    with pytest.raises(
        ValueError, match=r"\['MlpPolicy'\].*'MultiInputPolicy'.*FlattenObservation"
    ):
        ModelBasedDDPG("MultiInputPolicy", env)
    with pytest.raises(ValueError, match=r"flat \(1-D Box\).*FlattenObservation"):
        ModelBasedDDPG("MlpPolicy", env)
    model = ModelBasedDDPG("MlpPolicy", gym.wrappers.FlattenObservation(env), learning_starts=10)
    assert model.learn(20).num_timesteps == 20
    with pytest.raises(ValueError, match="policy must be one of .*got 'CnnPolicy'"):
        ModelBasedDDPG("CnnPolicy", "Pendulum-v1")


def test_demonstrations_from_npz(tmp_path):
    expert = np.random.default_rng(0).normal(size=(20, 3)).astype(np.float32)
    np.savez(tmp_path / "demo.npz", observations=expert, next_observations=expert + 1)
    model = make_model(demonstrations=tmp_path / "demo.npz")
    assert model.demonstrations.shape == (40, 3)
    np.savez(tmp_path / "bad.npz", states=expert)
    with pytest.raises(ValueError, match="observations"):
        make_model(demonstrations=str(tmp_path / "bad.npz"))


@pytest.mark.parametrize("demo_reward_form", ["difference", "state"])
@pytest.mark.parametrize("demo_reward", ["replace", "add"])
def test_demo_reward_changes_the_rewards(demo_reward, demo_reward_form):
    # Expert states: the pendulum upright and still
    expert = np.tile(np.array([[1.0, 0.0, 0.0]], dtype=np.float32), (50, 1))
    model = make_model(
        demonstrations=expert, demo_reward=demo_reward, demo_reward_form=demo_reward_form
    )
    before = params(model.demo_discriminator)
    model.learn(150)
    assert not same(before, params(model.demo_discriminator))
    assert np.isfinite(model.logger.name_to_value["train/demo_discriminator_loss"])

    data = model.replay_buffer.sample(64)
    obs, next_obs, env_rewards = data.observations, data.next_observations, data.rewards
    with torch.no_grad():
        rewards = model.training_rewards(obs, next_obs, env_rewards)
        disc, norm = model.demo_discriminator, model.normalizer.obs

        def demo_reward_of(after: torch.Tensor) -> torch.Tensor:
            score = disc(norm(after))
            return score - disc(norm(obs)) if demo_reward_form == "difference" else score

        demo = demo_reward_of(next_obs)
        # The model's reward of (s, a) is the same function of s and G(s, a)
        model_next_obs, model_rewards, _ = model._model_step(obs, data.actions)
        model_demo = demo_reward_of(model_next_obs)
        if demo_reward == "add":
            model_demo = model_demo + model.reward_model(model.dynamics.inputs(obs, data.actions))
    expected = demo if demo_reward == "replace" else env_rewards + demo
    torch.testing.assert_close(rewards, expected)
    torch.testing.assert_close(model_rewards, model_demo)
    assert not torch.allclose(rewards, env_rewards)
    # In "replace" mode the env reward is not modelled at all; termination is, in both
    assert ("train/reward_model_loss" in model.logger.name_to_value) == (demo_reward == "add")
    assert np.isfinite(model.logger.name_to_value["train/termination_loss"])


def optimizer_steps(module: torch.nn.Module) -> int:
    """How many steps ``module.optimizer`` (Adam) has taken."""
    return int(next(iter(module.optimizer.state.values()))["step"])


@pytest.mark.parametrize("demo_train_freq", [1, 3])
def test_demo_discriminator_trains_in_train_on_its_own_frequency(demo_train_freq):
    model = make_model(
        demonstrations=np.zeros((10, 3), dtype=np.float32), demo_train_freq=demo_train_freq
    )
    model.learn(150)  # no callback: train() updates L
    assert model._n_updates == 50  # one gradient step per env step after learning_starts=100
    # L is warmed up with the models (20 updates), then updated every demo_train_freq steps
    assert optimizer_steps(model.demo_discriminator) == 20 + 50 // demo_train_freq
    assert optimizer_steps(model.dynamics) == 20 + 50
    assert np.isfinite(model.logger.name_to_value["train/demo_wasserstein"])


class EdgeEnv(gym.Env):
    """x moves by 0.3 * action from [0.3, 0.9); crossing x = 1 ends the episode by a termination or
    a truncation (``end``), and a 30-step time limit truncates it otherwise. Reward 1 a step."""

    observation_space = gym.spaces.Box(-10, 10, (1,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def __init__(self, end: str = "terminated"):
        self.end = end

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = self.np_random.uniform(0.3, 0.9), 0
        return np.array([self.x], np.float32), {}

    def step(self, action):
        self.x += 0.3 * float(action[0])
        self.t += 1
        crossed = self.x > 1
        terminated = crossed and self.end == "terminated"
        truncated = (crossed and self.end == "truncated") or self.t >= 30
        return np.array([self.x], np.float32), 1.0, terminated, truncated, {}


def edge_termination_probability(end: str, **kwargs) -> tuple[float, float]:
    """The termination model's probability on EdgeEnv (``end``) after fitting 600 random
    transitions (500 model updates): at (x, a) pairs that cross x = 1 (0.95 or 0.9, pushing +1),
    the smallest, and at pairs far from it (0.3 or 0.5, pushing -1 or 0), the largest."""
    model = make_model(
        EdgeEnv(end),
        learning_starts=600,
        model_warmup_steps=500,
        model_learning_rate=1e-2,
        batch_size=64,
        policy_kwargs=dict(net_arch=[16], model_net_arch=[16]),
        **kwargs,
    )
    model.learn(600)  # random actions only
    assert model.replay_buffer.dones.sum() >= 20  # enough episodes cross
    model.train(gradient_steps=1, batch_size=64)  # the 500 model updates, then one more
    with torch.no_grad():
        crossing = model.termination_probability(torch.tensor([[0.95], [0.9]]), torch.ones(2, 1))
        far = model.termination_probability(
            torch.tensor([[0.3], [0.5]]), torch.tensor([[-1.0], [0.0]])
        )
    return crossing.min().item(), far.max().item()


def test_termination_model_learns_terminal_transitions():
    crossing, far = edge_termination_probability("terminated")
    assert crossing > 0.7 and far < 0.05


def test_truncations_are_not_learned_as_terminations():
    # The buffer takes truncations out of the sampled dones (handle_timeout_termination=True)
    crossing, far = edge_termination_probability("truncated")
    assert crossing < 0.05 and far < 0.05
    # Counted as terminations (as the critic then does too), they are learnt as such
    crossing, _ = edge_termination_probability(
        "truncated", replay_buffer_kwargs={"handle_timeout_termination": False}
    )
    assert crossing > 0.7


def test_model_return_is_cut_at_predicted_terminals():
    model = make_model()
    model.learn(150)
    obs = torch.as_tensor(model.replay_buffer.observations[:32, 0])
    actions = torch.as_tensor(model.replay_buffer.actions[:32, 0])
    termination_bias = model.reward_model.net[-1].bias
    with torch.no_grad():
        rewards = model.reward_model(model.dynamics.inputs(obs, actions))
        values = model.critic(model.dynamics.predict_next_obs(obs, actions))
        p_terminal = model.termination_probability(obs, actions)
        expected = rewards + model.gamma * (1 - p_terminal) * values
        torch.testing.assert_close(model.model_return(obs, actions), expected)
        # A certain termination leaves the reward alone; none, the reward and the whole value
        termination_bias[1] = 50.0
        torch.testing.assert_close(model.model_return(obs, actions), rewards)
        termination_bias[1] = -50.0
        torch.testing.assert_close(model.model_return(obs, actions), rewards + model.gamma * values)
    # Without the termination model the episode always goes on
    plain = make_model(termination_model=False)
    plain.learn(150)
    with torch.no_grad():
        rewards = plain.reward_model(plain.dynamics.inputs(obs, actions))
        values = plain.critic(plain.dynamics.predict_next_obs(obs, actions))
        torch.testing.assert_close(plain.model_return(obs, actions), rewards + plain.gamma * values)
    with pytest.raises(ValueError, match="termination_model=False"):
        plain.termination_probability(obs, actions)


def test_timeouts_are_not_terminations():
    # Pendulum only ends by its 200-step time limit
    model = make_model(learning_starts=1000)
    model.learn(400)
    buffer = model.replay_buffer
    assert buffer.dones.sum() == 2 and buffer.timeouts.sum() == 2
    assert buffer._get_samples(np.arange(400)).dones.sum() == 0
    model = make_model(
        learning_starts=1000, replay_buffer_kwargs={"handle_timeout_termination": False}
    )
    model.learn(400)
    assert model.replay_buffer._get_samples(np.arange(400)).dones.sum() == 2


def test_progress_bar_and_tensorboard(tmp_path):
    model = make_model(tensorboard_log=str(tmp_path))
    model.learn(120, progress_bar=True)
    assert list((tmp_path / "ModelBasedDDPG_1").glob("events.out.tfevents.*"))


class ImageObsEnv(gym.Env):
    observation_space = gym.spaces.Box(0, 1, (4, 4), np.float32)
    action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


class DictObsEnv(ImageObsEnv):
    observation_space = gym.spaces.Dict({"x": gym.spaces.Box(-1, 1, (3,), np.float32)})


@pytest.mark.parametrize("env", [ImageObsEnv, DictObsEnv])
def test_only_flat_observations(env):
    with pytest.raises(
        ValueError,
        match=r"flat \(1-D Box\) observation space.*gymnasium.wrappers.FlattenObservation",
    ):
        make_model(env())
    # The advice works
    model = make_model(gym.wrappers.FlattenObservation(env()))
    assert len(model.observation_space.shape) == 1


def test_set_env_checks_the_spaces_too():
    model = make_model()
    with pytest.raises(ValueError, match="FlattenObservation"):
        model.set_env(DictObsEnv())


def test_learning_after_loading_without_env_says_how_to_give_one(tmp_path):
    make_model().save(tmp_path / "model.zip")
    loaded = ModelBasedDDPG.load(tmp_path / "model.zip")
    with pytest.raises(ValueError, match=r"pass env= to ModelBasedDDPG.load, or call set_env"):
        loaded.learn(10)


def test_loading_another_algorithms_file_is_refused(tmp_path):
    student = CoachGANStudent("MlpPolicy", gym.make("Tennis2D-v0", n_joints=3, control="pose"))
    student.save(tmp_path / "student.zip")
    with pytest.raises(
        ValueError,
        match=r"student.zip holds a model whose policy is coachgan_sb3.coachgan.policies"
        r".CoachGANPolicy \(a policy of coachgan_sb3.CoachGANStudent\), not a ModelBasedDDPG: "
        r"load it with coachgan_sb3.CoachGANStudent.load",
    ):
        ModelBasedDDPG.load(tmp_path / "student.zip")
    # A file object is read the same way
    with open(tmp_path / "student.zip", "rb") as file, pytest.raises(ValueError, match="holds"):
        ModelBasedDDPG.load(file)


def test_float64_observations():
    # MuJoCo envs observe float64: the replay buffer keeps it, the models must cope
    model = make_model("Reacher-v5", demonstrations=np.zeros((5, 10)), demo_reward="add")
    assert model.replay_buffer.observations.dtype == np.float64
    model.learn(120)
    assert np.isfinite(model.logger.name_to_value["train/actor_loss"])
    assert np.isfinite(model.logger.name_to_value["train/demo_discriminator_loss"])
