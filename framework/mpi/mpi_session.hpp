// Joining an MPI job without linking libmpi: under mpirun (or --mpi) libaacher_mpi.so is dlopened, MPI initialised,
// and its collective offered to plugins as the host extension "aacher.collective/1" (docs/mpi.md).
#pragma once

#include <string>

#include "aacher/agent.h"
#include "aacher_mpi.h"

namespace aacher::host {

// Why this process should join an MPI job, e.g. "started by mpirun (OMPI_COMM_WORLD_SIZE=2)" or "--mpi";
// "" when it should not (no launcher variables and not forced).
std::string mpi_launch_reason(bool forced);

// The library to load: $AACHER_MPI_LIBRARY when set, else layout().mpi_library (an installed tree's
// lib/aacher/libaacher_mpi.so, a build tree's <folder of the aacher binary>/../lib/libaacher_mpi.so).
std::string mpi_library_path();

class MpiSession {
 public:
  // Loads `library`, initialises MPI and offers the collective to every PluginHost of the process. Throws
  // std::runtime_error naming the library and the dlopen/MPI error; `reason` says why MPI was wanted.
  MpiSession(const std::string &library, const std::string &reason);
  ~MpiSession();  // withdraws the collective and finalises MPI (every rank must get here)
  MpiSession(const MpiSession &) = delete;
  MpiSession &operator=(const MpiSession &) = delete;

  const aacher_collective *collective() const { return collective_; }
  uint32_t rank() const { return collective_->rank; }
  uint32_t size() const { return collective_->size; }
  // Ends every rank of the job (MPI_Abort): for a failure the other ranks cannot see.
  [[noreturn]] void abort(int code);

 private:
  const aacher_mpi_api *api_ = nullptr;
  const aacher_collective *collective_ = nullptr;
};

}  // namespace aacher::host
