"""The reference a Kirchhoff plate's point stiffness is checked against: scikit-fem's Morley
element (a non-conforming quadratic triangle for the biharmonic problem, as in scikit-fem's
Kirchhoff plate example ``ex02``), an independent finite-element library.

scikit-fem is a test dependency (``pip install drake-clamp[test]``), imported here only when a
reference is asked for.  The mesh is a structured triangulation of n by m squares-or-nearly
(``elements_along``; m follows the aspect) whose vertices must hold the load points: a point
load's deflection is read at its vertex.  Morley's point deflection converges as h^2 (the
simply supported square's centre: +21% at 8 elements a side, +6.4% at 16, +1.9% at 32,
+0.56% at 64 against Timoshenko's 0.01160 P a^2 / D; ``docs/spatial.md``): it is too
compliant on coarse meshes and converges from that side.
"""

from __future__ import annotations

import numpy as np

SUPPORTS = ("cantilever", "simply_supported")


def point_compliance_m_per_N(length_m: float, width_m: float, thickness_m: float,
                             youngs_modulus_Pa: float, poissons_ratio: float, locations_m,
                             support: str = "cantilever", elements_along: int = 32) -> np.ndarray:
    """The deflection per newton of a point load normal to the plate at each location (x, y)
    (m; the plate over 0 <= x <= length, -width/2 <= y <= width/2), each load alone.
    ``support``: ``cantilever``, clamped along x = 0 (w = w_n = 0) and free elsewhere; or
    ``simply_supported`` on all four edges (w = 0).  Raises ValueError if a location is not
    a vertex of the mesh."""
    from skfem import Basis, BilinearForm, ElementTriMorley, MeshTri, asm, condense
    from skfem.helpers import dd, ddot, eye, trace
    from scipy.sparse.linalg import splu

    if support not in SUPPORTS:
        raise ValueError(f"support {support!r}: one of {', '.join(SUPPORTS)}")
    n = int(elements_along)
    m = max(2, int(round(n * width_m / length_m)))
    mesh = MeshTri.init_tensor(np.linspace(0.0, length_m, n + 1),
                               np.linspace(-width_m / 2, width_m / 2, m + 1))
    mesh = mesh.with_boundaries({
        "clamp": lambda x: np.isclose(x[0], 0.0),
        "others": lambda x: (np.isclose(x[0], length_m) | np.isclose(x[1], -width_m / 2)
                             | np.isclose(x[1], width_m / 2)),
    })
    basis = Basis(mesh, ElementTriMorley())
    E, nu, t = youngs_modulus_Pa, poissons_ratio, thickness_m

    @BilinearForm
    def bending(u, v, w):  # M(u) : K(v), M = t^3/12 C(K), plane-stress C
        def C(T):
            return E / (1 + nu) * (T + nu / (1 - nu) * eye(trace(T), 2))
        return t**3 / 12.0 * ddot(C(dd(u)), dd(v))

    K = asm(bending, basis)
    if support == "cantilever":
        fixed = basis.get_dofs("clamp").all()
    else:
        fixed = basis.get_dofs({"clamp", "others"}).all("u")
    vertex_dofs = basis.nodal_dofs[0]
    loads = np.zeros((K.shape[0], 0))
    picked = []
    for x, y in np.atleast_2d(locations_m):
        k = int(np.argmin(np.hypot(mesh.p[0] - x, mesh.p[1] - y)))
        if np.hypot(mesh.p[0, k] - x, mesh.p[1, k] - y) > 1e-9 * length_m:
            raise ValueError(f"({x}, {y}) m is not a vertex of the {n} x {m} mesh")
        f = np.zeros((K.shape[0], 1))
        f[vertex_dofs[k], 0] = 1.0
        loads = np.hstack([loads, f])
        picked.append(vertex_dofs[k])
    A, _, _, free = condense(K, np.zeros(K.shape[0]), D=fixed)
    solution = splu(A.tocsc()).solve(loads[free])
    where = {dof: i for i, dof in enumerate(free)}
    return np.array([solution[where[dof], i] for i, dof in enumerate(picked)])
