"""Synthetic SigLab campaigns with ground truth, built on fdlab's own simulator.

* :mod:`fdlab.synth.shaker`: the rig's physics (shaker, armature, force cell, sledge);
* :mod:`fdlab.synth.acquisition`: sampling, sensors, ranges, 16-bit quantisation;
* :mod:`fdlab.synth.sweep`: the drive levels of a sweep (up, then down);
* :mod:`fdlab.synth.scene_file`: the TOML scene files of ``synthetic/``;
* :mod:`fdlab.synth.truth`: the ground truth of a record;
* :mod:`fdlab.synth.generate`: the campaign writer (``fdlab synth``).
"""
