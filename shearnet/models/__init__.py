"""The pluggable Python models shearnet ships: contact models, repulsion, integrators and
boundaries (each implements an interface of :mod:`shearnet.interfaces`; the numba kernels they
call stay in ``contact/``, ``boundary/`` and ``hydro/``)."""
