"""The engine side: every loop that drives LAMMPS or LIGGGHTS (packing, loading, the LIGGGHTS child,
the stability probe) and what observes it between chunks (servo, bond-state recorder, energy sampler,
checkpoints). It reads plans made by ``cdem.generator`` and returns what it measured."""
