"""Policies behind one small interface, for the evaluator and the comparison.

One module per job; this package's ``__init__`` imports none of them, so importing the
base layer does not pull in the registry:

- :mod:`agents.policies.base` -- the :class:`~agents.policies.base.Policy` protocol,
  :class:`~agents.policies.base.PolicyError`, the env's public parts
  (:func:`~agents.policies.base.plant_of`, :func:`~agents.policies.base.interface_of`) and
  the height <-> action helpers (imports nothing else of ``agents``);
- :mod:`agents.policies.fixed` -- :class:`FixedHeights` (no toe, the paper's toe, the
  hand-tuned heights), :class:`SlopeScheduledHeights` (hand-tuned heights per slope bin)
  and the ``tune-heights`` files;
- :mod:`agents.policies.sb3` -- :class:`SB3Policy`, a trained Stable-Baselines3 agent from
  a run directory, with its saved VecNormalize statistics applied to the observation;
- :mod:`agents.policies.lqr` -- :class:`LQRPolicy`, the model-based step-to-step
  controller, at the heel strike or at mid-stance (the env's decision point);
- :mod:`agents.policies.mpc` -- :class:`ModelPredictiveHeights`, heights picked by
  rollouts of the exact model at each heel strike (the headroom of any height policy),
  and :class:`RolloutHeights`, at mid-stance, by rollouts under sampled pushes;
- :mod:`agents.policies.residual` -- :class:`ResidualPolicy`, a trained residual agent:
  a base policy's action corrected by the agent's;
- :mod:`agents.policies.registry` -- the named policies (:data:`NAMED_POLICIES`,
  :func:`register_policy`) and :func:`load_policy`: the only module that imports every
  implementation.
"""
