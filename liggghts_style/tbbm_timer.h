// Wall seconds a tbbm fix spends in its per-step hook on this rank, for the time split of the
// benchmarks (fix_modify ID timing FILE of fix tbbm/leapfrog writes them). MPI_Wtime: no effect on
// any result.
#pragma once

#include <mpi.h>

namespace tbbm_timer {

class Scope {
 public:
  explicit Scope(double &seconds) : seconds_(seconds), start_(MPI_Wtime()) {}
  ~Scope() { seconds_ += MPI_Wtime() - start_; }
  Scope(const Scope &) = delete;
  Scope &operator=(const Scope &) = delete;

 private:
  double &seconds_;
  double start_;
};

}  // namespace tbbm_timer
