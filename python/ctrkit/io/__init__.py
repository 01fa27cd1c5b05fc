"""File formats: robot, model, plant, scene, trajectory and telemetry files.

Modules here depend only on the C++ core (``ctrkit._core``) and ``ctrkit.errors``:
they turn files into descriptions and back, and never need the Python objects
built from them (Robot, Model) above them.
"""
