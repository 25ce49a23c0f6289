"""The ground floor: mechanics that needs no Drake, used by the scenario (its derived figures)
and by the station (its models) alike.

``beams``: Euler-Bernoulli bending and Saint-Venant torsion of rectangular sections, the free
length; ``plates``: Kirchhoff plate rigidity and the bushing lattice that stands for a plate;
``plate_reference``: a Morley-element plate (scikit-fem) to check the lattice against;
``cutting``: a drill's thrust and torque through a plate.  SI units throughout.
"""
