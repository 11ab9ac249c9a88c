# Writes a loose initial state for a small chute: a frozen base of type-2 spheres (d = 1) on a
# jittered square grid at z = 0, and type-1 spheres on a loose cubic lattice above it.
import random
random.seed(2026)
Lx, Ly = 12.0, 12.0
atoms = []
aid = 0
for i in range(12):
    for j in range(12):
        aid += 1
        atoms.append((aid, 2, 1.0, 1.0, (i + 0.5) + random.uniform(-0.1, 0.1), (j + 0.5) + random.uniform(-0.1, 0.1), 0.0))
nz = 14
for k in range(nz):
    for i in range(11):
        for j in range(11):
            aid += 1
            atoms.append((aid, 1, 1.0, 1.0, (i + 0.5) * Lx / 11 + random.uniform(-0.05, 0.05),
                          (j + 0.5) * Ly / 11 + random.uniform(-0.05, 0.05), 1.2 + 1.15 * k))
zmax = 1.2 + 1.15 * nz + 5
with open("init.data", "w") as f:
    f.write("loose small chute for granflow's LAMMPS reproduction test\n\n")
    f.write(f"{len(atoms)} atoms\n2 atom types\n\n0 {Lx} xlo xhi\n0 {Ly} ylo yhi\n-0.5 {zmax} zlo zhi\n\nAtoms # sphere\n\n")
    for a in atoms:
        f.write(" ".join(str(x) for x in a) + "\n")
