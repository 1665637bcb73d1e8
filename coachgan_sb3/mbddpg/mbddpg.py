import io
import os
import pathlib
from collections import defaultdict
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.buffers import NStepReplayBuffer, ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.type_aliases import (
    GymEnv,
    MaybeCallback,
    ReplayBufferSamples,
    Schedule,
)
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.td3.policies import Actor
from torch.nn import functional as F

from coachgan_envs.checks import check_int, check_number
from coachgan_envs.datasets import is_minari_dataset, minari_observations
from coachgan_sb3.checks import check_base_arguments, check_env_to_learn
from coachgan_sb3.mbddpg.buffers import ValueNStepReplayBuffer, ValueReplaySamples
from coachgan_sb3.mbddpg.policies import (
    EnvironmentModel,
    MlpPolicy,
    ModelBasedDDPGPolicy,
    ReplayNormalizer,
    RewardModel,
    ScoreNetwork,
    ValueCritic,
)
from coachgan_sb3.nn import SATURATION_BOUND, saturation_penalty, wgan_critic_step
from coachgan_sb3.serialization import CheckedLoad

if TYPE_CHECKING:
    from minari import MinariDataset

SelfModelBasedDDPG = TypeVar("SelfModelBasedDDPG", bound="ModelBasedDDPG")

DEMO_REWARD_MODES = ("replace", "add")
DEMO_REWARD_FORMS = ("difference", "state")


def _check_n_step_arguments(
    n_steps: int,
    replay_buffer_class: type[ReplayBuffer] | None,
    optimize_memory_usage: bool,
    demonstrations: Any,
) -> None:
    if replay_buffer_class is not None and issubclass(replay_buffer_class, NStepReplayBuffer):
        raise ValueError(
            "replay_buffer_class must not be an NStepReplayBuffer (G and r model one-step "
            "transitions): pass n_steps for n-step returns in the critic's targets"
        )
    if n_steps == 1:
        return
    if replay_buffer_class is not None and not issubclass(
        replay_buffer_class, ValueNStepReplayBuffer
    ):
        raise ValueError(
            f"n_steps > 1 needs replay_buffer_class None or a ValueNStepReplayBuffer, got "
            f"{replay_buffer_class.__name__}"
        )
    if optimize_memory_usage:
        raise ValueError("n_steps > 1 needs optimize_memory_usage=False")
    if demonstrations is not None:
        raise ValueError(
            "n_steps > 1 needs demonstrations=None (the demonstration reward of a transition "
            "is not summed over n steps)"
        )


def _is_npz_file(demonstrations: Any) -> bool:
    """Whether ``demonstrations`` names a .npz file: an existing file, or a name ending in
    ``.npz`` (a missing one fails in ``np.load``, as it always did); other paths and names are
    Minari datasets."""
    if not isinstance(demonstrations, str | os.PathLike):
        return False
    path = pathlib.Path(demonstrations)
    return path.suffix == ".npz" or path.is_file()


def load_demonstrations(demonstrations: Any, obs_dim: int) -> np.ndarray:
    """Expert observations as a float32 ``(n, obs_dim)`` array, from an array, a .npz file or
    a Minari dataset.

    The .npz file stays the light format: one file, read with numpy alone. A Minari dataset (a
    ``minari.MinariDataset``, the id of a local one, or the path of its directory; the
    ``minari`` extra) gives every observation of its episodes, ``Dict`` ones flattened as
    ``FlattenObservation`` flattens them
    (:func:`~coachgan_envs.datasets.minari_observations`).
    """
    if is_minari_dataset(demonstrations) or (
        isinstance(demonstrations, str | os.PathLike) and not _is_npz_file(demonstrations)
    ):
        demonstrations = minari_observations(demonstrations, argument="demonstrations")
    elif isinstance(demonstrations, str | os.PathLike):
        with np.load(demonstrations) as data:
            if "observations" not in data:
                raise ValueError(
                    f"demonstrations file {demonstrations} has no 'observations' array "
                    f"(it holds {sorted(data.files)})"
                )
            arrays = [data["observations"]]
            # Transitions: their next observations are expert states too
            if "next_observations" in data:
                arrays.append(data["next_observations"])
        shapes = [a.shape for a in arrays]
        if len({s[1:] for s in shapes}) > 1:
            raise ValueError(f"demonstrations arrays have mismatched shapes {shapes}")
        demonstrations = np.concatenate(arrays)
    demos = np.asarray(demonstrations, dtype=np.float32)
    if demos.ndim != 2 or demos.shape[1] != obs_dim or demos.shape[0] == 0:
        raise ValueError(
            f"demonstrations must be expert observations of shape (n, {obs_dim}) with n >= 1, "
            f"got shape {demos.shape}"
        )
    if not np.isfinite(demos).all():
        raise ValueError("demonstrations contain NaN or infinite values")
    return demos


class ModelBasedDDPG(CheckedLoad, OffPolicyAlgorithm):
    """Model-based DDPG: an actor-critic whose actor learns through a learned, differentiable
    environment model (Dargazany, "Model-based actor-critic: GAN (model generator) + DRL
    (actor-critic)", following Huang et al. 2019, "Learning to Paint with Model-based Deep
    Reinforcement Learning", https://arxiv.org/abs/1903.04411).

    Networks: an actor pi(s); a state-value critic V(s) with a target copy; an environment
    generator G(s, a) predicting the change of state; a reward model r(s, a); a WGAN-GP
    transition critic D_m(s, a, s') (the adversarial model stream); and, with demonstrations, an
    expert-state critic L(s). All but the actor (it too with ``normalize_actor_input``) read
    observations, and G predicts changes of state, normalised by the replay buffer's running
    statistics, one module (``normalizer``) set once per ``train`` call (on Reacher-v5 the
    spreads of the coordinates differ by about 8x, and V on raw observations needs about twice
    the env steps to reach the benchmark's threshold). One gradient step:

    - G: MSE on the normalised change of state, plus ``adversarial_weight`` times the WGAN
      generator loss -D_m(s, a, G(s, a)); D_m gets ``transition_critic_steps`` WGAN-GP steps first.
      r: MSE on the environment's rewards; with ``termination_model``, its termination head:
      binary cross-entropy on the transitions' true terminations. (Every ``model_train_freq``
      gradient steps.)
    - L, with demonstrations: one WGAN-GP step, expert states against the batch's next states.
      (Every ``demo_train_freq`` gradient steps.)
    - Critic: V(s) (``n_critics`` networks) regressed on r + gamma * (1 - done) * V_target(s') on
      real transitions (``n_steps``: the n-step return), so it values states under the replayed
      behaviour; the actor improves on it one model step ahead. ``done`` excludes time-limit
      truncations, as in SB3 (``handle_timeout_termination=True`` in the replay buffer, the default;
      pass ``replay_buffer_kwargs`` to change it). With ``policy_correction=True`` the target also
      gets Q(s, pi(s)) - Q(s, a) from the model (see the parameter), so that V values the current
      actor. On the reachers the uncorrected V is far from the actor's returns on the states it
      visits (below them, or with 2 updates per env step far above them, the actor then steering G
      to where V is wrong); corrected it follows them.
    - Actor: maximises r(s, pi(s)) + gamma * (1 - p_T(s, pi(s))) * V(G(s, pi(s))), the gradient
      passing through G and r (whose parameters are frozen for this step), then V_target is
      polyak-updated.

    Terminal states: with ``termination_model=True`` (the default) the reward model has a second
    output, the logit of p_T(s, a), the probability that (s, a) ends the episode, learnt from the
    replay buffer's ``dones``, which exclude time-limit truncations
    (``handle_timeout_termination=True``, the default). The model's return stops there by that
    probability: r + gamma * (1 - p_T) * V(G(s, a)), in the actor's objective and in the policy
    correction's Q. Without it (``False``) the model assumes the episode goes on after every
    predicted state: exact for tasks that only end by a time limit (Pendulum, Reacher), biased
    near true terminal states otherwise, where V(G(s, a)) extrapolates the value of a state the
    episode never continues from. The critic itself learns from the real (masked) terminal
    transitions either way.

    Reward from demonstrations: with ``demonstrations``, a WGAN-GP critic L(s) learns to score
    expert states above the agent's (a Lipschitz critic keeps the reward on the scale of a state
    change), and the reward becomes L(s') - L(s) (``demo_reward_form="difference"``, the paper's)
    or L(s') (``"state"``), in place of the environment's (``demo_reward="replace"``) or added to
    it (``"add"``); the actor then uses L(G(s, a)) - L(s) or L(G(s, a)).

    Defaults: one set for every env, measured on five benchmark envs (``benchmarks/RESULTS.md``,
    "ModelBasedDDPG on one set of defaults"): one actor-critic update per env step with the
    models updated at each, the critic's policy correction and the termination model on, the
    adversarial stream, the actor's saturation penalty and its normalised observations off,
    one value network, model networks of [128, 128].
    With torch on two threads a busy 2-core machine ran it about 10x slower than on one: call
    ``torch.set_num_threads(1)`` there.

    Args:
        policy: the policy model to use (only ``"MlpPolicy"``: observations must be a flat Box).
        env: the environment to learn from (if registered in Gym, can be str), with a
            continuous (Box) action space and a flat (1-D Box) observation space (wrap others in
            ``gymnasium.wrappers.FlattenObservation``).
        learning_rate: learning rate for the actor's and critic's Adam optimizers (finite,
            > 0); it can be a function of the current progress remaining (from 1 to 0), whose
            value at 1 is checked.
        buffer_size: size of the replay buffer (an int >= 1).
        learning_starts: how many steps of the model to collect transitions for before
            learning starts (an int >= 0).
        batch_size: minibatch size for each gradient update (of every network), an int >= 1.
        tau: the soft update coefficient ("Polyak update", in (0, 1]) of V_target.
        gamma: the discount factor, in [0, 1].
        train_freq: update the model every ``train_freq`` steps (an int >= 1). Alternatively
            pass a tuple of frequency and unit like ``(5, "step")`` or ``(2, "episode")``.
        gradient_steps: how many gradient steps to do after each rollout (see ``train_freq``),
            an int >= 1; ``-1`` means as many gradient steps as steps done in the environment
            during the rollout.
        action_noise: the action noise type (None by default), this can help for hard
            exploration problems. Cf. ``common.noise`` for the different action noise types.
        replay_buffer_class: replay buffer class to use. If ``None``, SB3's ``ReplayBuffer``
            (with ``n_steps > 1``, :class:`~coachgan_sb3.mbddpg.buffers.ValueNStepReplayBuffer`,
            which gets the algorithm's ``n_steps`` and ``gamma``, also when passed here). SB3's
            ``NStepReplayBuffer`` is refused: G and r model one-step transitions.
        replay_buffer_kwargs: keyword arguments to pass to the replay buffer on creation,
            e.g. ``{"handle_timeout_termination": False}`` to treat truncations as terminations.
        optimize_memory_usage: enable a memory efficient variant of the replay buffer at a cost
            of more complexity. See
            https://github.com/DLR-RM/stable-baselines3/issues/37#issuecomment-637501195
        model_learning_rate: learning rate (constant, finite, > 0) of G, r, D_m and L.
        model_train_freq: update G, r and D_m every ``model_train_freq`` gradient steps (an
            int >= 1).
        model_warmup_steps: number of model updates (G, r, D_m and, with demonstrations, L)
            made, on the transitions collected during ``learning_starts``, before the first
            critic and actor update, so that neither starts by following an untrained model (an
            int >= 0).
        adversarial_weight: weight (finite, >= 0) of the WGAN generator loss in G's loss;
            ``0`` (the default) turns the adversarial stream off (no D_m is built or trained).
            The paper proposes it; at 0.1 on the five benchmark envs (five seeds each) it
            reached the thresholds in the same median env steps as without it on four and in
            more on one, at about 1.3x the time per step, and G's one-step error was no lower
            (``benchmarks/RESULTS.md``).
        policy_correction: correct the critic's target from the replayed action a to the
            actor's: r + gamma * (1 - done) * V_target(s') + Q(s, pi(s)) - Q(s, a), with the
            model's Q(s, a) = r(s, a) + gamma * (1 - p_T(s, a)) * V_target(G(s, a)). V then
            values the current actor rather than the mixture of past behaviours in the buffer,
            while the real reward and next state stay in the target (the model only prices the
            change of action); with ``n_steps > 1``, at each step the return sums (see
            ``n_steps``).
        n_critics: how many value networks V is (an int >= 1; TD3's clipped double learning at 2):
            each is regressed on the same targets, which read the smallest of V_target's values;
            the actor follows the first. The actor seeks the states G(s, pi(s)) where V is too
            high and the policy correction feeds those values back into V's targets, which can
            run V away (``train/critic_loss`` growing by orders of magnitude, seen on
            InvertedDoublePendulum-v5); two networks held it there with
            ``normalize_actor_input=True``. 1 by default: across the benchmark envs two were not
            a general win, at about 1.4x the time per env step (``benchmarks/RESULTS.md``).
        n_steps: rewards of real transitions V's targets sum before they bootstrap (an int
            >= 1; SB3's n-step returns): r_0 + ... + gamma^(n-1) r_(n-1) + gamma^n (1 - done)
            V_target(s_n), stopping early at the episode's end; G, r and the termination model
            still fit one-step transitions, which the buffer gives from the same states
            (:class:`~coachgan_sb3.mbddpg.buffers.ValueNStepReplayBuffer`). The later rewards are
            the replayed actions': with ``policy_correction`` each summed step k adds gamma^k
            (Q(s_k, pi(s_k)) - Q(s_k, a_k)) from the model (the off-policy correction of
            Harutyunyan et al.'s Q(lambda), 2016), so that the return values the current actor.
            1 by default: ``n_steps=3`` with ``n_critics=2`` took fewer median env steps to the
            thresholds (Pendulum-v1 1250 against 2250, Reacher-v5 4000 against 5000; with
            ``normalize_actor_input=True`` too, every InvertedDoublePendulum-v5 seed of five
            balanced, median 6500 against 10000) but about 2.1-2.7x DDPG's time per env step,
            against the defaults' 1.2-1.3x; with one network, or ``n_steps=5``, V ran away on the
            double pendulum (``benchmarks/RESULTS.md``). Not with ``demonstrations``, whose
            reward the buffer does not sum.
        termination_model: whether the reward model also predicts termination and the model's
            return stops at predicted terminal states (see "Terminal states" above); True or
            False. It learns from the replay buffer's ``dones``: with
            ``replay_buffer_kwargs={"handle_timeout_termination": False}`` these include
            time-limit truncations, which it then learns as terminations (as the critic does).
            With ``demo_reward="replace"`` r's network is trained for this head alone.
        saturation_penalty: weight (finite, >= 0) of a penalty added to the actor's loss, the
            squared excess of its pre-``tanh`` outputs over 2.5 (an action within 1.3% of its
            half range from a bound; :func:`~coachgan_sb3.nn.saturation_penalty`); exactly 0
            while the actor stays inside. An actor that the model's gradient pushes far into
            ``tanh``'s flat tail gets almost no gradient back and can stay at its bounds for good
            (one Hopper-v5 seed of four; it learnt with the penalty at 1). Off (0) by default:
            across the benchmark envs it did not pay (``benchmarks/RESULTS.md``).
            ``train/actor_saturated`` logs the share of pre-``tanh`` outputs past 2.5 either way.
        normalize_actor_input: whether the actor reads the observation standardised by the
            replay buffer's running statistics, as V, G and r do (True or False). On raw
            observations an offset or a wide spread is a large input that can push the actor's
            output into ``tanh``'s flat tail for good (beside a constant observation of 5 the
            actor stayed at its bound on two seeds of four, and on none normalised). Off by
            default, SB3's TD3 actor on raw observations: across the benchmark envs the gain was
            not general (fewer steps on three, two double-pendulum seeds of five lost with one
            value network; ``benchmarks/RESULTS.md``).
        transition_critic_steps: D_m updates per model update (WGAN-GP's several critic
            steps), an int >= 1.
        gradient_penalty_weight: WGAN-GP gradient penalty coefficient (lambda) of D_m and L,
            finite and >= 0.
        demonstrations: expert observations for the learned reward: an array of shape
            ``(n, obs_dim)``; a path to a ``.npz`` file with an ``observations`` array (and
            optionally ``next_observations``, also used as expert states); or a Minari dataset
            (a ``minari.MinariDataset``, the id of a local one or the path of its directory:
            every observation of its episodes). ``None``: env reward only.
        demo_reward: how the demonstration reward is used: ``"replace"`` the environment's
            reward, or ``"add"`` it to it (ignored without ``demonstrations``).
        demo_reward_form: the demonstration reward of a transition (s, s'): ``"difference"``,
            L(s') - L(s), the paper's; or ``"state"``, L(s'). A difference of one potential
            sums to about L(s_T) - L(s_0) over an episode, so it prices where the agent gets to
            and how soon, never the way: from demonstrations alone it reached Pendulum-v1's
            goal, but on Reacher-v5, whose reward charges the torques, it reached for the target
            with 8-15x the expert's torques and never scored 0.9 of the expert's return in 50000
            steps. L(s') on every step scores each state on the way; it met that goal on both
            (``benchmarks/RESULTS.md``). The default is the difference because L's offset is
            arbitrary (a WGAN critic's is), which ``"state"`` turns into a reward or a cost for
            every step lived: where episodes end by termination that biases how long the agent
            wants them to last.
        demo_train_freq: update L every ``demo_train_freq`` gradient steps (an int >= 1;
            ignored without ``demonstrations``).
        stats_window_size: window size for the rollout logging, specifying the number of
            episodes to average the reported success rate, mean episode length, and mean reward
            over (an int >= 1).
        tensorboard_log: the log location for tensorboard (if None, no logging).
        policy_kwargs: additional arguments to be passed to the policy on creation (see
            :class:`~coachgan_sb3.mbddpg.policies.ModelBasedDDPGPolicy`: ``net_arch``,
            ``model_net_arch``, ``activation_fn``, ...).
        verbose: verbosity level: 0 for no output, 1 for info messages (such as device or
            wrappers used), 2 for debug messages.
        seed: seed for the pseudo random generators (an int in [0, 2**32 - 1], or None).
        device: device (cpu, cuda, ...) on which the code should be run. Setting it to auto,
            the code will be run on the GPU if possible.
        _init_setup_model: whether or not to build the network at the creation of the instance.

    Raises:
        ValueError: for an argument outside its range above, a discrete action space or a
            non-flat observation space.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MlpPolicy}
    policy: ModelBasedDDPGPolicy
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
        policy: str | type[ModelBasedDDPGPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-3,
        buffer_size: int = 1_000_000,  # 1e6
        learning_starts: int = 100,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        model_learning_rate: float = 1e-3,
        model_train_freq: int = 1,
        model_warmup_steps: int = 200,
        adversarial_weight: float = 0.0,
        policy_correction: bool = True,
        n_critics: int = 1,
        n_steps: int = 1,
        termination_model: bool = True,
        saturation_penalty: float = 0.0,
        normalize_actor_input: bool = False,
        transition_critic_steps: int = 1,
        gradient_penalty_weight: float = 10.0,
        demonstrations: "np.ndarray | str | os.PathLike[str] | MinariDataset | None" = None,
        demo_reward: str = "replace",
        demo_reward_form: str = "difference",
        demo_train_freq: int = 1,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: torch.device | str = "auto",
        _init_setup_model: bool = True,
    ):
        # Check what can be checked before an environment is made (the env in _wrap_env)
        check_base_arguments(learning_rate, stats_window_size, verbose, seed)
        if isinstance(policy, str) and policy not in self.policy_aliases:
            hint = (
                ": for a Dict observation (a goal env) wrap the env in "
                "gymnasium.wrappers.FlattenObservation and use 'MlpPolicy'"
                if policy == "MultiInputPolicy"
                else ""
            )
            raise ValueError(
                f"policy must be one of {sorted(self.policy_aliases)} or a "
                f"ModelBasedDDPGPolicy subclass, got {policy!r}{hint}"
            )
        for name, value, minimum in (
            ("buffer_size", buffer_size, 1),
            ("learning_starts", learning_starts, 0),
            ("batch_size", batch_size, 1),
            ("model_train_freq", model_train_freq, 1),
            ("n_critics", n_critics, 1),
            ("n_steps", n_steps, 1),
            ("model_warmup_steps", model_warmup_steps, 0),
            ("transition_critic_steps", transition_critic_steps, 1),
            ("demo_train_freq", demo_train_freq, 1),
        ):
            check_int(name, value, minimum)
        frequency, unit = (
            train_freq
            if isinstance(train_freq, tuple) and len(train_freq) == 2
            else (train_freq, "step")
        )
        check_int("train_freq", frequency)
        if unit not in ("step", "episode"):
            raise ValueError(f"train_freq's unit must be 'step' or 'episode', got {unit!r}")
        # -1 is SB3's "as many gradient steps as env steps in the rollout"
        if isinstance(gradient_steps, bool) or gradient_steps != -1:
            try:
                check_int("gradient_steps", gradient_steps)
            except ValueError:
                raise ValueError(
                    "gradient_steps must be an integer >= 1 (or -1: as many as the rollout's env "
                    f"steps), got {gradient_steps!r}"
                ) from None
        check_number("model_learning_rate", model_learning_rate, low=0.0, strict=True)
        check_number("adversarial_weight", adversarial_weight, low=0.0)
        check_number("gradient_penalty_weight", gradient_penalty_weight, low=0.0)
        check_number("saturation_penalty", saturation_penalty, low=0.0)
        check_number("tau", tau, low=0.0, strict=True, high=1.0)
        check_number("gamma", gamma, low=0.0, high=1.0)
        for name, flag in (
            ("policy_correction", policy_correction),
            ("termination_model", termination_model),
            ("normalize_actor_input", normalize_actor_input),
        ):
            if not isinstance(flag, bool):
                raise ValueError(f"{name} must be True or False, got {flag!r}")
        _check_n_step_arguments(n_steps, replay_buffer_class, optimize_memory_usage, demonstrations)
        if demo_reward not in DEMO_REWARD_MODES:
            raise ValueError(f"demo_reward must be one of {DEMO_REWARD_MODES}, got {demo_reward!r}")
        if demo_reward_form not in DEMO_REWARD_FORMS:
            raise ValueError(
                f"demo_reward_form must be one of {DEMO_REWARD_FORMS}, got {demo_reward_form!r}"
            )

        super().__init__(
            policy,
            env,
            learning_rate,
            buffer_size,
            learning_starts,
            batch_size,
            tau,
            gamma,
            train_freq,
            gradient_steps,
            action_noise=action_noise,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            policy_kwargs=policy_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            seed=seed,
            sde_support=False,
            # Checked in _wrap_env, to raise a ValueError rather than SB3's AssertionError
            supported_action_spaces=None,
            support_multi_env=True,
        )

        self.model_learning_rate = model_learning_rate
        self.model_train_freq = model_train_freq
        self.model_warmup_steps = model_warmup_steps
        self.adversarial_weight = adversarial_weight
        self.policy_correction = policy_correction
        self.n_critics = n_critics
        self.n_steps = n_steps
        self.termination_model = termination_model
        self.saturation_penalty = saturation_penalty
        self.normalize_actor_input = normalize_actor_input
        self.transition_critic_steps = transition_critic_steps
        self.gradient_penalty_weight = gradient_penalty_weight
        self.demo_reward = demo_reward
        self.demo_reward_form = demo_reward_form
        self.demo_train_freq = demo_train_freq
        self.demonstrations = (
            None
            if demonstrations is None
            else load_demonstrations(demonstrations, self.observation_space.shape[0])
        )
        # A copy: SB3 keeps the caller's dict, which may be reused for another algorithm
        self.policy_kwargs = dict(
            self.policy_kwargs,
            model_learning_rate=model_learning_rate,
            use_transition_critic=adversarial_weight > 0,
            use_demo_discriminator=self.demonstrations is not None,
            use_termination_model=termination_model,
            normalize_actor_input=normalize_actor_input,
            n_critics=n_critics,
        )
        self._n_model_updates = 0
        # Running statistics of the observations and state changes stored in the replay buffer
        self._obs_rms: RunningMeanStd | None = None
        self._delta_rms: RunningMeanStd | None = None

        if _init_setup_model:
            self._setup_model()

    @staticmethod
    def _wrap_env(env: GymEnv, verbose: int = 0, monitor_wrapper: bool = True) -> VecEnv:
        # Every env comes in here (construction, ``load`` and ``set_env``), and before SB3's own
        # checks, whose advice for a Dict observation (MultiInputPolicy) does not apply here
        env = OffPolicyAlgorithm._wrap_env(env, verbose, monitor_wrapper)
        if not isinstance(env.action_space, spaces.Box):
            raise ValueError(
                f"ModelBasedDDPG needs a continuous (Box) action space, got {env.action_space}"
            )
        if not (
            isinstance(env.observation_space, spaces.Box) and len(env.observation_space.shape) == 1
        ):
            raise ValueError(
                "ModelBasedDDPG needs a flat (1-D Box) observation space, got "
                f"{env.observation_space}: wrap it in gymnasium.wrappers.FlattenObservation (for "
                "a VecEnv, each of its envs)"
            )
        return env

    def _setup_model(self) -> None:
        if self.n_steps > 1 and self.replay_buffer_class is None:
            self.replay_buffer_class = ValueNStepReplayBuffer
        if self.replay_buffer_class is not None and issubclass(
            self.replay_buffer_class, ValueNStepReplayBuffer
        ):
            # The algorithm's n_steps and gamma, also for a buffer class passed in; a copy: the
            # caller's dict may serve another algorithm
            self.replay_buffer_kwargs = {
                **self.replay_buffer_kwargs,
                "n_steps": self.n_steps,
                "gamma": self.gamma,
            }
        # SB3 would make its NStepReplayBuffer (n-step transitions alone) or warn about ours
        n_steps, self.n_steps = self.n_steps, 1
        try:
            super()._setup_model()
        finally:
            self.n_steps = n_steps
        self._create_aliases()
        # What the policy was built with: files saved before the termination model have none
        self.termination_model = self.policy.use_termination_model
        self.normalize_actor_input = self.policy.normalize_actor_input
        self.n_critics = self.policy.n_critics
        if self._obs_rms is None:
            self._obs_rms = RunningMeanStd(shape=self.observation_space.shape)
            self._delta_rms = RunningMeanStd(shape=self.observation_space.shape)

    def _create_aliases(self) -> None:
        self.actor = self.policy.actor
        self.critic = self.policy.critic
        self.critic_target = self.policy.critic_target
        self.dynamics = self.policy.dynamics
        self.reward_model = self.policy.reward_model
        self.transition_critic = self.policy.transition_critic
        self.demo_discriminator = self.policy.demo_discriminator
        self.normalizer = self.policy.normalizer

    @property
    def _uses_reward_model(self) -> bool:
        """Whether the env's reward is modelled (r's reward output is trained and used)."""
        return self.demo_discriminator is None or self.demo_reward == "add"

    @property
    def _trains_reward_model(self) -> bool:
        """Whether r's network is trained: for the reward, the termination head or both."""
        return self._uses_reward_model or self.termination_model

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        # Switch to train mode (this affects batch norm / dropout)
        self.policy.set_training_mode(True)
        # Update learning rate according to lr schedule
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        # Every network but the actor (it too with normalize_actor_input) reads these
        # statistics: set once per call
        assert self._obs_rms is not None and self._delta_rms is not None
        self.normalizer.set_statistics(self._obs_rms, self._delta_rms)

        # Detached tensors, read once at the end of the call rather than one .item() per loss
        losses: dict[str, list[torch.Tensor]] = defaultdict(list)
        # The models first fit the transitions collected during learning_starts
        while self._n_model_updates < self.model_warmup_steps:
            replay_data = self._sample(batch_size)
            self._train_model(replay_data, losses)
            if self.demo_discriminator is not None:
                self._train_demo_discriminator(replay_data, losses)

        actor_params = list(self.actor.parameters())
        for _ in range(gradient_steps):
            self._n_updates += 1
            replay_data = self._sample(batch_size)
            # The models, each on its own frequency
            if self._n_updates % self.model_train_freq == 0:
                self._train_model(replay_data, losses)
            if self.demo_discriminator is not None and self._n_updates % self.demo_train_freq == 0:
                self._train_demo_discriminator(replay_data, losses)
            # The critic's update leaves the actor as it is: one forward serves both updates
            obs = replay_data.observations
            pre_tanh = self._actor_pre_tanh(obs)
            actions = torch.tanh(pre_tanh)
            # The model's step from (s, pi(s)), with its graph for the actor's loss; detached, it
            # also prices the policy correction (G, r and L do not change in between)
            own_next_obs, own_rewards, own_continues = self._model_step(obs, actions)

            target_values = self._value_targets(
                replay_data, own_next_obs, own_rewards, own_continues, losses
            )
            # One regression per value network, on the same targets (summed, as TD3's)
            values = self.critic.all_values(obs)
            critic_loss = sum(F.mse_loss(v, target_values) for v in values.split(1, dim=1))
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()

            # The actor's gradient flows through V, G and r (and L) without changing them: the
            # backward pass goes to the actor's parameters only (no requires_grad toggling)
            own_values = self.critic(own_next_obs)
            actor_loss = -self._model_value(own_rewards, own_continues, own_values).mean()
            if self.saturation_penalty:
                actor_loss = actor_loss + self.saturation_penalty * saturation_penalty(pre_tanh)
            self.actor.optimizer.zero_grad()
            actor_loss.backward(inputs=actor_params)
            self.actor.optimizer.step()

            polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
            losses["critic_loss"].append(critic_loss.detach())
            losses["actor_loss"].append(actor_loss.detach())
            losses["actor_saturated"].append((pre_tanh.abs() > SATURATION_BOUND).float().mean())

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/n_model_updates", self._n_model_updates, exclude="tensorboard")
        for key, values in losses.items():
            self.logger.record(f"train/{key}", torch.stack(values).mean().item())

    @torch.no_grad()
    def _value_targets(
        self,
        replay_data: ReplayBufferSamples,
        own_next_obs: torch.Tensor,
        own_rewards: torch.Tensor,
        own_continues: torch.Tensor | None,
        losses: dict[str, list[torch.Tensor]],
    ) -> torch.Tensor:
        """V's regression targets on ``replay_data``, corrected to the actor's actions as
        ``policy_correction`` says, given the model's step from them (G(s, pi(s)), its reward
        and probability of going on)."""
        obs = replay_data.observations
        n_step = isinstance(replay_data, ValueReplaySamples)
        if n_step:
            # n-step returns (no demonstrations: their rewards are not summed in the buffer)
            rewards, next_obs = replay_data.value_rewards, replay_data.value_next_observations
            discounts = (1 - replay_data.value_dones) * replay_data.value_discounts
        else:
            next_obs = replay_data.next_observations
            rewards = self.training_rewards(obs, next_obs, replay_data.rewards)
            discounts = (1 - replay_data.dones) * self.gamma
        losses["reward"].append(rewards.mean())
        if not self.policy_correction:
            return rewards + discounts * self._target_values(next_obs)
        replayed = self._model_step(obs, replay_data.actions)
        states = [next_obs, own_next_obs, replayed[0]]
        if n_step:
            # The return's later replayed actions are priced too, each at its state
            later_obs = replay_data.value_observations.flatten(0, 1)
            later_own = self._model_step(later_obs, self.actor(later_obs))
            later_replayed = self._model_step(later_obs, replay_data.value_actions.flatten(0, 1))
            states += [later_own[0], later_replayed[0]]
        # V_target of the real next states and of the model's, in one forward pass
        values = self._target_values(torch.cat(states)).split([len(x) for x in states])
        correction = self._model_value(own_rewards, own_continues, values[1]) - self._model_value(
            replayed[1], replayed[2], values[2]
        )
        losses["policy_correction"].append(correction.abs().mean())
        if n_step:
            later = self._model_value(later_own[1], later_own[2], values[3]) - self._model_value(
                later_replayed[1], later_replayed[2], values[4]
            )
            weights = replay_data.value_weights  # gamma^k, 0 past the return's end
            correction = correction + (later.view(weights.shape) * weights).sum(1, keepdim=True)
        return rewards + discounts * values[0] + correction

    def _target_values(self, obs: torch.Tensor) -> torch.Tensor:
        """V_target(s), the smallest of its networks' values (TD3's clipped double learning)."""
        return self.critic_target.all_values(obs).min(dim=1, keepdim=True).values

    def _actor_pre_tanh(self, obs: torch.Tensor) -> torch.Tensor:
        """The actor's outputs before its final tanh (SB3's TD3 ``Actor``: ``mu`` ends in one)."""
        features = self.actor.extract_features(obs, self.actor.features_extractor)
        return self.actor.mu[:-1](features)

    def _train_model(
        self, replay_data: ReplayBufferSamples, losses: dict[str, list[torch.Tensor]]
    ) -> None:
        """One update of r, D_m (``transition_critic_steps`` of them) and G on ``replay_data``."""
        self._n_model_updates += 1
        obs, actions = replay_data.observations, replay_data.actions
        inputs = self.dynamics.inputs(obs, actions)
        target = self.normalizer.delta(replay_data.next_observations - obs)
        # One forward of G: detached, its prediction is D_m's fake sample (G does not change
        # before its own step below)
        predicted = self.dynamics.net(inputs)

        critic = self.transition_critic
        if critic is not None:
            fake = torch.cat([inputs, predicted.detach()], dim=1)
            real = torch.cat([inputs, target], dim=1)
            for _ in range(self.transition_critic_steps):
                critic_loss, wasserstein, _ = wgan_critic_step(
                    critic, critic.optimizer, real, fake, self.gradient_penalty_weight
                )
            losses["transition_critic_loss"].append(critic_loss)
            losses["transition_wasserstein"].append(wasserstein)

        dynamics_loss = F.mse_loss(predicted, target)
        loss = dynamics_loss
        if critic is not None:
            adversarial_loss = -critic(torch.cat([inputs, predicted], dim=1)).mean()
            loss = loss + self.adversarial_weight * adversarial_loss
            losses["dynamics_adversarial_loss"].append(adversarial_loss.detach())
        losses["dynamics_loss"].append(dynamics_loss.detach())
        trained = [self.dynamics]
        if self._trains_reward_model:
            # r's parameters are not G's: the sum's backward pass gives each its own gradient
            rewards, termination_logits = self.reward_model.outputs(inputs)
            if self._uses_reward_model:
                reward_loss = F.mse_loss(rewards, replay_data.rewards)
                loss = loss + reward_loss
                losses["reward_model_loss"].append(reward_loss.detach())
            if termination_logits is not None:
                # The sampled dones are true terminations: the buffer takes time-limit
                # truncations out of them (handle_timeout_termination)
                termination_loss = F.binary_cross_entropy_with_logits(
                    termination_logits, replay_data.dones
                )
                loss = loss + termination_loss
                losses["termination_loss"].append(termination_loss.detach())
            trained.append(self.reward_model)
        for net in trained:
            net.optimizer.zero_grad()
        # To G's and r's parameters only: D_m is not trained by G's loss
        loss.backward(inputs=[p for net in trained for p in net.parameters()])
        for net in trained:
            net.optimizer.step()

    def model_return(
        self, obs: torch.Tensor, actions: torch.Tensor, critic: ValueCritic | None = None
    ) -> torch.Tensor:
        """The actor's objective r(s, a) + gamma * (1 - p_T(s, a)) * V(G(s, a)), differentiable
        in ``actions`` (``critic``: the V to use, the trained one by default; p_T: the
        termination model's probability, 0 without it)."""
        critic = self.critic if critic is None else critic
        next_obs, rewards, continues = self._model_step(obs, actions)
        return self._model_value(rewards, continues, critic(next_obs))

    def termination_probability(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """p_T(s, a), the termination model's probability that (s, a) ends the episode, shape
        ``(batch, 1)``.

        Raises:
            ValueError: if the model was built with ``termination_model=False``.
        """
        _, logits = self.reward_model.outputs(self.dynamics.inputs(obs, actions))
        if logits is None:
            raise ValueError("this model has no termination model (termination_model=False)")
        return torch.sigmoid(logits)

    def _model_step(
        self, obs: torch.Tensor, actions: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """G's next state from (s, a), the model's reward (r(s, a); with demonstrations
        L(G(s, a)) - L(s) or L(G(s, a)) in place of it or added to it) and 1 - p_T(s, a), the
        probability that the episode goes on (``None`` without the termination model)."""
        # G and r read the same (normalised s, a): built once; r's one forward pass gives the
        # reward and the termination logit
        inputs = self.dynamics.inputs(obs, actions)
        next_obs = obs + self.normalizer.delta.inverse(self.dynamics.net(inputs))
        rewards, continues = None, None
        if self._trains_reward_model:
            reward, termination_logits = self.reward_model.outputs(inputs)
            if self._uses_reward_model:
                rewards = reward
            if termination_logits is not None:
                continues = torch.sigmoid(-termination_logits)  # 1 - p_T, exact near p_T = 1
        if self.demo_discriminator is not None:
            demo_rewards = self._demo_rewards(obs, next_obs)
            rewards = demo_rewards if rewards is None else demo_rewards + rewards
        assert rewards is not None  # without demonstrations r is always used
        return next_obs, rewards, continues

    def _model_value(
        self, rewards: torch.Tensor, continues: torch.Tensor | None, values: torch.Tensor
    ) -> torch.Tensor:
        """rewards + gamma * continues * values (continues ``None``: 1)."""
        if continues is None:
            return rewards + self.gamma * values
        return rewards + self.gamma * continues * values

    def training_rewards(
        self, obs: torch.Tensor, next_obs: torch.Tensor, env_rewards: torch.Tensor
    ) -> torch.Tensor:
        """The rewards of real transitions the critic learns from: the env's, or with
        demonstrations L(s') - L(s) or L(s') (``demo_reward_form``) in place of them or added to
        them (``demo_reward``)."""
        if self.demo_discriminator is None:
            return env_rewards
        demo_rewards = self._demo_rewards(obs, next_obs)
        return demo_rewards if self.demo_reward == "replace" else env_rewards + demo_rewards

    def _demo_rewards(self, obs: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
        assert self.demo_discriminator is not None
        if self.demo_reward_form == "state":
            return self.demo_discriminator(self.normalizer.obs(next_obs))
        # L(s') and L(s) in one forward pass
        scores = self.demo_discriminator(self.normalizer.obs(torch.cat([next_obs, obs])))
        after, before = scores.chunk(2)
        return after - before

    def _train_demo_discriminator(
        self, replay_data: ReplayBufferSamples, losses: dict[str, list[torch.Tensor]]
    ) -> None:
        """One WGAN-GP update of L(s): expert states (real) against ``replay_data``'s next
        states (fake)."""
        assert self.demo_discriminator is not None and self.demonstrations is not None
        disc = self.demo_discriminator
        idx = torch.randint(len(self.demonstrations), (len(replay_data.observations),)).numpy()
        expert = self.normalizer.obs(torch.as_tensor(self.demonstrations[idx], device=self.device))
        agent = self.normalizer.obs(replay_data.next_observations)
        loss, wasserstein, _ = wgan_critic_step(
            disc, disc.optimizer, expert, agent, self.gradient_penalty_weight
        )
        losses["demo_discriminator_loss"].append(loss)
        losses["demo_wasserstein"].append(wasserstein)

    def _sample(self, batch_size: int) -> ReplayBufferSamples:
        data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
        # The buffer keeps the space's dtype (float64 for MuJoCo envs); the models are float32
        data = data._replace(
            observations=data.observations.float(), next_observations=data.next_observations.float()
        )
        if isinstance(data, ValueReplaySamples):
            data = data._replace(
                value_next_observations=data.value_next_observations.float(),
                value_observations=data.value_observations.float(),
            )
        return data

    def _update_normalization(self, obs: np.ndarray, next_obs: np.ndarray) -> None:
        assert self._obs_rms is not None and self._delta_rms is not None
        # G sees what ``replay_buffer.sample`` returns: normalised by VecNormalize if there is one
        if self._vec_normalize_env is not None:
            obs = self._vec_normalize_env.normalize_obs(obs)
            next_obs = self._vec_normalize_env.normalize_obs(next_obs)
        self._obs_rms.update(obs)
        self._delta_rms.update(next_obs - obs)

    def _store_transition(
        self,
        replay_buffer: ReplayBuffer,
        buffer_action: np.ndarray,
        new_obs: np.ndarray | dict[str, np.ndarray],
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
        # Read the transition back from the buffer: it holds the true terminal observations
        pos = (replay_buffer.pos - 1) % replay_buffer.buffer_size
        obs = replay_buffer.observations[pos]
        if replay_buffer.optimize_memory_usage:
            next_obs = replay_buffer.observations[(pos + 1) % replay_buffer.buffer_size]
        else:
            next_obs = replay_buffer.next_observations[pos]
        self._update_normalization(obs, next_obs)

    def load_replay_buffer(
        self,
        path: str | pathlib.Path | io.BufferedIOBase,
        truncate_last_traj: bool = True,
    ) -> None:
        """Load a replay buffer from a pickle file, and the normalisation statistics from it.

        Args:
            path: path to the pickled replay buffer.
            truncate_last_traj: only used with ``HerReplayBuffer`` (see SB3's
                ``OffPolicyAlgorithm.load_replay_buffer``).
        """
        super().load_replay_buffer(path, truncate_last_traj)
        buffer = self.replay_buffer
        assert buffer is not None
        size = buffer.size()
        obs = buffer.observations[:size]
        if buffer.optimize_memory_usage:
            next_obs = buffer.observations[(np.arange(size) + 1) % buffer.buffer_size]
        else:
            next_obs = buffer.next_observations[:size]
        shape = self.observation_space.shape
        self._obs_rms = RunningMeanStd(shape=shape)
        self._delta_rms = RunningMeanStd(shape=shape)
        self._update_normalization(obs.reshape(-1, *shape), next_obs.reshape(-1, *shape))

    def learn(
        self: SelfModelBasedDDPG,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "ModelBasedDDPG",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfModelBasedDDPG:
        check_env_to_learn(self)
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            "actor",
            "critic",
            "critic_target",
            "dynamics",
            "reward_model",
            "transition_critic",
            "demo_discriminator",
            "normalizer",
        ]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        trained = ["actor", "critic", "dynamics", "reward_model"]
        trained += [
            name
            for name in ("transition_critic", "demo_discriminator")
            if getattr(self, name) is not None
        ]
        return ["policy", *(f"{name}.optimizer" for name in trained)], []
