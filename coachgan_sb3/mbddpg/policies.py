"""Policy and model networks of ModelBasedDDPG.

The policy owns every network the algorithm trains, so that ``policy.state_dict()`` (and therefore
``save``/``load``) covers all of them:

- ``actor`` pi(s), a deterministic tanh policy (SB3's TD3 actor, on the normalised observation
  with ``normalize_actor_input``);
- ``critic`` V(s), a state-value network, and its polyak-averaged copy ``critic_target``;
- ``dynamics`` G(s, a), the environment model predicting the normalised change of state;
- ``reward_model`` r(s, a), fitted to the environment's rewards, and with the termination model
  a second output of the same network, the logit of the probability that (s, a) ends the
  episode;
- ``transition_critic`` D_m(s, a, s'), the WGAN-GP critic of the adversarial model stream
  (``None`` when that stream is off);
- ``demo_discriminator`` L(s), the expert-vs-agent state critic of the demonstration reward
  (``None`` without demonstrations);
- ``normalizer``, the replay buffer's statistics that every network reads (the actor only with
  ``normalize_actor_input``). It is one module held by ``critic``, ``critic_target``,
  ``dynamics`` (and then ``actor``) as well, so its buffers appear under each of their keys in
  the state dict, all of them one tensor.
"""

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.policies import BaseModel, BasePolicy
from stable_baselines3.common.preprocessing import (
    get_action_dim,
    get_flattened_obs_dim,
    preprocess_obs,
)
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.torch_layers import (
    BaseFeaturesExtractor,
    FlattenExtractor,
    create_mlp,
)
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.td3.policies import Actor
from torch import nn

from coachgan_envs.checks import check_ints
from coachgan_sb3.nn import Standardizer, fused_adam_kwargs

# WGAN-GP critics are usually trained with a low first-moment decay (Gulrajani et al. 2017).
CRITIC_ADAM_BETAS = (0.5, 0.9)


class ReplayNormalizer(nn.Module):
    """The replay buffer's running statistics, as buffers saved with the weights.

    ``obs`` standardises observations (what G, r, D_m, L, V and V_target read), ``delta``
    changes of state (what G predicts and D_m judges). Identity until the algorithm sets them.

    Args:
        obs_dim: size of the (flat) observation.
    """

    def __init__(self, obs_dim: int) -> None:
        super().__init__()
        self.obs = Standardizer(obs_dim)
        self.delta = Standardizer(obs_dim)

    @torch.no_grad()
    def set_statistics(self, obs_rms: RunningMeanStd, delta_rms: RunningMeanStd) -> None:
        """Take the running statistics of the observations and of their changes."""
        for standardizer, rms in ((self.obs, obs_rms), (self.delta, delta_rms)):
            standardizer.mean.copy_(torch.as_tensor(rms.mean))
            standardizer.std.copy_(torch.as_tensor(np.sqrt(rms.var + 1e-8)))


class ValueCritic(BaseModel):
    """State-value network V(s) of the normalised observation.

    Args:
        observation_space: observation space.
        action_space: action space (unused by the network, kept for SB3's ``BaseModel``).
        net_arch: hidden layer sizes.
        features_extractor: network to extract features (a ``nn.Flatten()`` for vectors).
        features_dim: number of features.
        normalizer: the statistics the observation is standardised with, shared: V_target
            reads the same module as V (buffers only, which the polyak update leaves alone).
        activation_fn: activation function.
        normalize_images: whether to divide image observations by 255.
        n_critics: how many value networks, each initialised on its own (TD3's twin critics
            at 2): ``forward`` is the first's, :meth:`all_values` all of them.
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        net_arch: list[int],
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        normalizer: ReplayNormalizer,
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
        n_critics: int = 1,
    ):
        super().__init__(
            observation_space,
            action_space,
            features_extractor=features_extractor,
            normalize_images=normalize_images,
        )
        self.normalizer = normalizer
        # The first keeps its name: files saved with one critic load
        self.v_net = nn.Sequential(*create_mlp(features_dim, 1, net_arch, activation_fn))
        self.twin_nets = nn.ModuleList(
            nn.Sequential(*create_mlp(features_dim, 1, net_arch, activation_fn))
            for _ in range(n_critics - 1)
        )

    def _features(self, obs: torch.Tensor) -> torch.Tensor:
        return self.extract_features(self.normalizer.obs(obs), self.features_extractor)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.v_net(self._features(obs))

    def all_values(self, obs: torch.Tensor) -> torch.Tensor:
        """Every value network's V(s), shape ``(batch, n_critics)``."""
        features = self._features(obs)
        return torch.cat([self.v_net(features), *(net(features) for net in self.twin_nets)], dim=1)


class NormalizedActor(Actor):
    """SB3's TD3 actor on the normalised observation.

    Args:
        normalizer: the statistics the observation is standardised with (shared).
        **kwargs: the arguments of :class:`~stable_baselines3.td3.policies.Actor`.
    """

    def __init__(self, *, normalizer: ReplayNormalizer, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.normalizer = normalizer

    def extract_features(  # type: ignore[override]
        self, obs: torch.Tensor, features_extractor: BaseFeaturesExtractor
    ) -> torch.Tensor:
        # After SB3's preprocessing (a float cast for a Box), as V and G read it
        preprocessed = preprocess_obs(obs, self.observation_space, self.normalize_images)
        return features_extractor(self.normalizer.obs(preprocessed))


class EnvironmentModel(nn.Module):
    """Environment generator G(s, a): predicts the next observation as ``s + delta``.

    The network sees the normalised observation and the (already [-1, 1]) action and outputs the
    normalised change of state.

    Args:
        obs_dim: size of the (flat) observation.
        action_dim: size of the action.
        net_arch: hidden layer sizes.
        normalizer: the statistics of observations and changes of state (shared).
        activation_fn: activation function.
    """

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        net_arch: list[int],
        normalizer: ReplayNormalizer,
        activation_fn: type[nn.Module] = nn.ReLU,
    ):
        super().__init__()
        self.normalizer = normalizer
        self.net = nn.Sequential(
            *create_mlp(obs_dim + action_dim, obs_dim, net_arch, activation_fn)
        )

    def inputs(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """(normalised s, a): what G, the reward model and D_m read."""
        return torch.cat([self.normalizer.obs(obs), actions], dim=1)

    def forward(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """The normalised predicted change of state."""
        return self.net(self.inputs(obs, actions))

    def predict_next_obs(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """The predicted next observation, differentiable in ``obs`` and ``actions``."""
        return obs + self.normalizer.delta.inverse(self(obs, actions))


class ScoreNetwork(nn.Module):
    """An MLP from a flat input to one score.

    The transition critic D_m(s, a, s') and the demonstration discriminator L(s) are of this
    shape (the reward model, :class:`RewardModel`, too without its termination head).

    Args:
        input_dim: size of the input vector.
        net_arch: hidden layer sizes.
        activation_fn: activation function.
    """

    def __init__(
        self, input_dim: int, net_arch: list[int], activation_fn: type[nn.Module] = nn.ReLU
    ):
        super().__init__()
        self.net = nn.Sequential(*create_mlp(input_dim, 1, net_arch, activation_fn))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class RewardModel(nn.Module):
    """Reward model r(s, a), optionally with a termination head: one MLP whose one forward pass
    gives the reward and the logit of the probability that (s, a) ends the episode by a true
    termination (not a time limit).

    Args:
        input_dim: size of the input vector (the normalised observation and the action).
        net_arch: hidden layer sizes.
        activation_fn: activation function.
        termination_head: whether the network has the termination output (a second column).
    """

    def __init__(
        self,
        input_dim: int,
        net_arch: list[int],
        activation_fn: type[nn.Module] = nn.ReLU,
        termination_head: bool = False,
    ):
        super().__init__()
        self.termination_head = termination_head
        self.net = nn.Sequential(
            *create_mlp(input_dim, 2 if termination_head else 1, net_arch, activation_fn)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The predicted reward, shape ``(batch, 1)``."""
        return self.outputs(x)[0]

    def outputs(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The predicted reward and termination logit, each ``(batch, 1)`` (the logit ``None``
        without the head), from one forward pass."""
        out = self.net(x)
        if not self.termination_head:
            return out, None
        return out[:, :1], out[:, 1:]


#: The normaliser's statistics as files saved before it was one module name them.
_OLD_NORMALIZER_KEYS = {
    "obs.mean": "dynamics.obs_mean",
    "obs.std": "dynamics.obs_std",
    "delta.mean": "dynamics.delta_mean",
    "delta.std": "dynamics.delta_std",
}


def _shared_normalizer_keys(state_dict: Mapping[str, Any]) -> Mapping[str, Any]:
    """``state_dict`` with the statistics that G, V and V_target each held (all set from the
    same replay buffer) under the keys of the one normaliser they now share."""
    if "dynamics.obs_mean" not in state_dict:
        return state_dict
    old_keys = {
        f"{net}.{stat}" for net in ("critic", "critic_target") for stat in ("obs_mean", "obs_std")
    }
    state = {
        k: v
        for k, v in state_dict.items()
        if k not in old_keys | set(_OLD_NORMALIZER_KEYS.values())
    }
    for holder in ("", "critic.", "critic_target.", "dynamics."):
        for new, old in _OLD_NORMALIZER_KEYS.items():
            state[f"{holder}normalizer.{new}"] = state_dict[old]
    return state


class ModelBasedDDPGPolicy(BasePolicy):
    """Policy class (actor, value critic and model networks) for ModelBasedDDPG.

    Args:
        observation_space: observation space (a flat ``Box``).
        action_space: action space (a ``Box``).
        lr_schedule: learning rate schedule of the actor and the critic.
        net_arch: hidden layer sizes (each >= 1) of the actor and the critic: a list shared by
            both, or a dict ``{"pi": [...], "vf": [...]}`` (``"vf"``: V(s), there is no
            Q-network). Default ``[400, 300]`` (DDPG's).
        model_net_arch: hidden layer sizes (each >= 1) of G, r, D_m and L. Default ``[128, 128]``.
        activation_fn: activation function of every network.
        model_learning_rate: learning rate of G, r, D_m and L (constant).
        use_transition_critic: whether to build D_m (the adversarial model stream).
        use_demo_discriminator: whether to build L (the demonstration reward).
        use_termination_model: whether r has a termination head (``False`` by default, as in
            the files saved before it existed).
        normalize_actor_input: whether the actor reads the observation standardised by
            ``normalizer`` (:class:`NormalizedActor`), as every other network does; ``False``
            by default, as in the files saved before it existed (their actors read raw
            observations).
        n_critics: how many value networks V is (:class:`ValueCritic`); 1 by default, as in the
            files saved before the twin critics.
        features_extractor_class: features extractor of the actor and the critic.
        features_extractor_kwargs: keyword arguments to pass to the features extractor.
        normalize_images: whether to normalize images or not, dividing by 255.0.
        optimizer_class: the optimizer to use, ``torch.optim.Adam`` by default.
        optimizer_kwargs: additional keyword arguments, excluding the learning rate, to pass to
            the actor, critic, G and r optimizers (D_m and L use Adam with betas (0.5, 0.9)).
            Adam is fused (``fused=True``, :func:`~coachgan_sb3.nn.fused_adam_kwargs`) unless
            they set ``fused``, ``foreach`` or ``differentiable``; D_m's and L's always are.

    Raises:
        ValueError: for a ``net_arch`` dict with keys other than ``"pi"`` and ``"vf"``, or a
            layer size below 1.
    """

    actor: Actor
    critic: ValueCritic
    critic_target: ValueCritic
    dynamics: EnvironmentModel
    reward_model: RewardModel
    transition_critic: ScoreNetwork | None
    demo_discriminator: ScoreNetwork | None
    normalizer: ReplayNormalizer

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        model_net_arch: list[int] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        model_learning_rate: float = 1e-3,
        use_transition_critic: bool = True,
        use_demo_discriminator: bool = False,
        use_termination_model: bool = False,
        normalize_actor_input: bool = False,
        n_critics: int = 1,
        features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[torch.optim.Optimizer] = torch.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
    ):
        super().__init__(
            observation_space,
            action_space,
            features_extractor_class,
            features_extractor_kwargs,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            squash_output=True,
            normalize_images=normalize_images,
        )
        if net_arch is None:
            net_arch = [400, 300]
        if isinstance(net_arch, dict):
            # "vf", not TD3's "qf": the critic is a state-value network
            if set(net_arch) != {"pi", "vf"}:
                raise ValueError(
                    "net_arch as a dict must have the keys 'pi' (the actor) and 'vf' (the value "
                    f"critic V(s)) and no others, got the keys {sorted(net_arch)}"
                )
            actor_arch = list(check_ints("net_arch['pi']", net_arch["pi"]))
            critic_arch = list(check_ints("net_arch['vf']", net_arch["vf"]))
        else:
            actor_arch = critic_arch = list(check_ints("net_arch", net_arch))
        self.net_arch = net_arch
        self.actor_arch = actor_arch
        self.critic_arch = critic_arch
        self.model_net_arch = (
            [128, 128]
            if model_net_arch is None
            else list(check_ints("model_net_arch", model_net_arch))
        )
        self.activation_fn = activation_fn
        self.model_learning_rate = model_learning_rate
        self.use_transition_critic = use_transition_critic
        self.use_demo_discriminator = use_demo_discriminator
        self.use_termination_model = use_termination_model
        self.normalize_actor_input = normalize_actor_input
        self.n_critics = n_critics
        self._build(lr_schedule)

    def _build(self, lr_schedule: Schedule) -> None:
        obs_dim = get_flattened_obs_dim(self.observation_space)
        action_dim = get_action_dim(self.action_space)
        self.normalizer = ReplayNormalizer(obs_dim)
        common = dict(
            observation_space=self.observation_space,
            action_space=self.action_space,
            activation_fn=self.activation_fn,
            normalize_images=self.normalize_images,
        )

        def make(cls: type[BaseModel], arch: list[int], **kwargs: Any) -> Any:
            extractor = self.make_features_extractor()
            return cls(
                net_arch=arch,
                features_extractor=extractor,
                features_dim=extractor.features_dim,
                **common,
                **kwargs,
            ).to(self.device)

        self.actor = (
            make(NormalizedActor, self.actor_arch, normalizer=self.normalizer)
            if self.normalize_actor_input
            else make(Actor, self.actor_arch)
        )
        critic = dict(normalizer=self.normalizer, n_critics=self.n_critics)
        self.critic = make(ValueCritic, self.critic_arch, **critic)
        self.critic_target = make(ValueCritic, self.critic_arch, **critic)
        self.critic_target.load_state_dict(self.critic.state_dict())
        # The target is only ever polyak-updated, never in train mode
        self.critic_target.set_training_mode(False)

        model_arch, act = self.model_net_arch, self.activation_fn
        self.dynamics = EnvironmentModel(obs_dim, action_dim, model_arch, self.normalizer, act)
        self.reward_model = RewardModel(
            obs_dim + action_dim, model_arch, act, termination_head=self.use_termination_model
        )
        self.transition_critic = (
            ScoreNetwork(2 * obs_dim + action_dim, model_arch, act)
            if self.use_transition_critic
            else None
        )
        self.demo_discriminator = (
            ScoreNetwork(obs_dim, model_arch, act) if self.use_demo_discriminator else None
        )

        lr = lr_schedule(1)  # type: ignore[call-arg]
        kwargs = fused_adam_kwargs(self.optimizer_class, self.optimizer_kwargs)
        self.actor.optimizer = self.optimizer_class(self.actor.parameters(), lr=lr, **kwargs)
        self.critic.optimizer = self.optimizer_class(self.critic.parameters(), lr=lr, **kwargs)
        for net in (self.dynamics, self.reward_model):
            net.optimizer = self.optimizer_class(  # type: ignore[assignment]
                net.parameters(), lr=self.model_learning_rate, **kwargs
            )
        for net in (self.transition_critic, self.demo_discriminator):
            if net is not None:
                net.optimizer = torch.optim.Adam(  # type: ignore[assignment]
                    net.parameters(),
                    lr=self.model_learning_rate,
                    betas=CRITIC_ADAM_BETAS,
                    fused=True,
                )

    def load_state_dict(
        self, state_dict: Mapping[str, Any], strict: bool = True, assign: bool = False
    ):
        # Files saved before the one normaliser hold a copy of its statistics per network
        return super().load_state_dict(_shared_normalizer_keys(state_dict), strict, assign)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            dict(
                net_arch=self.net_arch,
                model_net_arch=self.model_net_arch,
                activation_fn=self.activation_fn,
                model_learning_rate=self.model_learning_rate,
                use_transition_critic=self.use_transition_critic,
                use_demo_discriminator=self.use_demo_discriminator,
                use_termination_model=self.use_termination_model,
                normalize_actor_input=self.normalize_actor_input,
                n_critics=self.n_critics,
                lr_schedule=self._dummy_schedule,
                optimizer_class=self.optimizer_class,
                optimizer_kwargs=self.optimizer_kwargs,
                features_extractor_class=self.features_extractor_class,
                features_extractor_kwargs=self.features_extractor_kwargs,
            )
        )
        return data

    def forward(self, observation: PyTorchObs, deterministic: bool = False) -> torch.Tensor:
        return self._predict(observation, deterministic=deterministic)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> torch.Tensor:
        # The actor is deterministic: ``deterministic`` is ignored, as in SB3's TD3
        return self.actor(observation)

    def set_training_mode(self, mode: bool) -> None:
        self.actor.set_training_mode(mode)
        self.critic.set_training_mode(mode)
        for net in (
            self.dynamics,
            self.reward_model,
            self.transition_critic,
            self.demo_discriminator,
        ):
            if net is not None:
                net.train(mode)
        self.training = mode


MlpPolicy = ModelBasedDDPGPolicy
