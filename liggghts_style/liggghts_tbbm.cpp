/* liggghts-tbbm: Debian's LIGGGHTS with the TBBM fix styles registered (tbbm_register.cpp).
   Behaves like `liggghts` (same command line: -in deck, -echo, -log, -var, ...). */

#include <mpi.h>

#include "input.h"
#include "lammps.h"

int main(int argc, char **argv) {
  MPI_Init(&argc, &argv);
  LAMMPS_NS::LAMMPS *lmp = new LAMMPS_NS::LAMMPS(argc, argv, MPI_COMM_WORLD);
  lmp->input->file();
  delete lmp;
  MPI_Barrier(MPI_COMM_WORLD);
  MPI_Finalize();
  return 0;
}
