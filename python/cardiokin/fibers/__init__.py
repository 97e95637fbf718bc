"""Myocardial fibre fields.

- :mod:`cardiokin.fibers.analytic`: helix/transverse field of a cylinder-like ventricle,
  constant fibres (re-exported here).
- :mod:`cardiokin.fibers.laplace`: P1 finite-element Laplace–Dirichlet solves and gradients.
- :mod:`cardiokin.fibers.rules`: rule-based fibres and the transmural depth (Bayer et al.
  2012; the paper's Fig. 7B depth field).
- :mod:`cardiokin.fibers.strokes`: sketched fibres from orientation strokes.
- :mod:`cardiokin.fibers.transfer`: imported per-vertex or per-cell fibres.

The submodules other than ``analytic`` import SciPy; they are imported on use, so that
``cardiokin.geometry`` (which needs only the analytic fields) stays light.
"""

from cardiokin.fibers.analytic import constant_fibers, helix_angle, helix_fibers

__all__ = ["constant_fibers", "helix_angle", "helix_fibers"]
