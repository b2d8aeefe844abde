"""Subclassing in user code: a new force law in a script, no packaging, no registration.

A polymer-brush-like soft repulsion f(h) = k (L − h) for 0 < h < L (linear in the overlap of
the brushes, thickness L), added to frictionless contacts. Run:  python examples/user_subclass.py
"""
import numpy as np

from shearnet.engine import Simulation
from shearnet.interfaces import ForceModel, PairForces
from shearnet.models.contact import FrictionlessContact
from shearnet.packing import random_packing
from shearnet.units import Units


class Brush(ForceModel):
    name = "brush"
    group = "brush"              # its own stress group in samples
    needs = frozenset()          # only pair geometry
    param_names = ("stiffness", "thickness")

    def __init__(self, stiffness=50.0, thickness=0.04):
        self.stiffness = stiffness   # internal (hydrodynamic) force units per a
        self.thickness = thickness   # L, units of a

    def forces(self, state, pairs):
        h = pairs.r - state.radius[pairs.i] - state.radius[pairs.j]
        mag = self.stiffness * np.clip(self.thickness - h, 0.0, self.thickness)
        zero = np.zeros((len(h), 3))
        return PairForces(-mag[:, None] * pairs.n, zero, zero, None)  # on i, away from j


def main(strain=0.02):
    pk = random_packing(40, 0.5, seed=1)
    sim = Simulation(pk.positions, pk.radii, pk.box, contact=FrictionlessContact(kn="2000h"),
                     forces=[Brush(stiffness=50.0, thickness=0.04)], units=Units("h", 1.0))
    sim.run(strain)
    smp = sim.sample(per_particle=False)
    pressure = -(smp.stress["brush"][0] + smp.stress["brush"][4] + smp.stress["brush"][5]) / 3
    print(f"strain {smp.strain:.3f}: viscosity {smp.derived['viscosity']:.3f}, brush pressure {pressure:.4f}")
    return sim, smp


if __name__ == "__main__":
    main()
