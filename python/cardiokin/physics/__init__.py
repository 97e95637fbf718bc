"""Physics-based reference solver: quasi-static, large-deformation, nearly incompressible
hyperelasticity with active fibre stress (P2–P1 Taylor–Hood finite elements; mm, kPa).

    from cardiokin.physics import Guccione, MechanicsProblem
    problem = MechanicsProblem(points, tets, Guccione(C=2, bf=8, bt=2, bfs=4), fibers=f0)
    problem.clamp(base_vertices)                 # or clamp(base_vertices, components="z")
    problem.add_pressure(endo_triangles, "endo")
    state = problem.solve(pressure={"endo": 15.0}, active_tension=60.0, steps=10)
    state.positions, state.newton_iterations, state.time_s

See docs/physics.md for the formulation and its verification.
"""

from cardiokin.physics.active import active_stress_tangent, force_length
from cardiokin.physics.materials import Guccione, Material, MooneyRivlin, NeoHookean
from cardiokin.physics.mesh import P2Mesh
from cardiokin.physics.newton import NewtonError, NewtonSettings
from cardiokin.physics.problem import MechanicsProblem, MechanicsState

__all__ = ["Guccione", "Material", "MechanicsProblem", "MechanicsState", "MooneyRivlin",
           "NeoHookean", "NewtonError", "NewtonSettings", "P2Mesh", "active_stress_tangent",
           "force_length"]
