"""Screw-axis workbench: instantaneous screw axes of rigid multibody systems.

Modules, in pipeline order (imports point down the list only):

* :mod:`workbench.screw` -- closed-form screw axes of twists (pure numerical code)
* :mod:`workbench.mechanism` -- the mechanism description (bodies, joints)
* :mod:`workbench.kinematics` -- C·u = 0: mobility, redundancy, singularities, modes
* :mod:`workbench.simulate` -- Exudyn models, trajectories, numerical twists, validation
* :mod:`workbench.cli` -- the ``workbench`` command
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
