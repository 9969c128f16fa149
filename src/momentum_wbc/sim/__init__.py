"""MuJoCo simulation of the library's controllers (optional extra ``sim``): plant, scenarios, logs, plots, CLI.

This is the only package of momentum-wbc that imports mujoco.
"""
