"""Training and build tools for what ringcap ships; never imported by a workflow stage.

- ``python -m ringcap.training.train_detector`` / ``train_pose``: the demo ONNX person detector and 2D pose network
  (:mod:`ringcap.training.nets` the networks and their ONNX export, :mod:`ringcap.training.data` the samples
  from synthetic bouts) -> ``src/ringcap/models/assets/``.
- ``python -m ringcap.training.train_priors``: the boxing pose priors (GMM, VPoser) -> ``src/ringcap/fit/assets/``.
- ``python -m ringcap.training.build_from_anny``: the shipped body model from PyPI ``anny`` (its own venv, see
  ``envs/bodybuild.txt``) -> ``src/ringcap/body/assets/``.

They import the runtime packages (detect, pose2d, synth, body, fit); no runtime package imports them, so editing a
tool re-runs no stage and a stage never loads torch's training code through them.
"""
