#include "mpi_session.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <stdexcept>

#include "common/layout.hpp"
#include "common/log.hpp"
#include "plugins/plugin_host.hpp"

namespace aacher::host {

std::string mpi_launch_reason(bool forced) {
  if (forced) return "--mpi";
  // OpenMPI's mpirun, PMIx launchers (OpenMPI 5, srun --mpi=pmix), MPICH's hydra.
  for (const char *var : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK"})
    if (const char *v = std::getenv(var)) return std::string("started by an MPI launcher (") + var + "=" + v + ")";
  return "";
}

std::string mpi_library_path() {
  if (const char *p = std::getenv("AACHER_MPI_LIBRARY"); p && *p) return p;
  return layout().mpi_library;
}

MpiSession::MpiSession(const std::string &library, const std::string &reason) {
  auto fail = [&](const std::string &what) {
    throw std::runtime_error("MPI wanted (" + reason + ") but " + what +
                             " (build the target aacher_mpi, or point AACHER_MPI_LIBRARY at the library)");
  };
  dlerror();
  // RTLD_GLOBAL: OpenMPI's own components, which it dlopens, resolve libmpi symbols globally.
  void *handle = dlopen(library.c_str(), RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
  if (!handle) {
    const char *e = dlerror();
    fail("cannot load the MPI library '" + library + "': " + (e ? e : "unknown dlopen error"));
  }
  api_ = static_cast<const aacher_mpi_api *>(dlsym(handle, AACHER_MPI_API_SYMBOL));
  if (!api_ || !api_->init || !api_->collective || !api_->finalize || !api_->abort)
    fail("'" + library + "' has no complete '" AACHER_MPI_API_SYMBOL "' table");
  char error[1024] = {0};
  if (!api_->init(error, sizeof error)) fail("MPI initialisation through '" + library + "' failed: " + error);
  collective_ = api_->collective();
  if (!collective_) fail("'" + library + "' gave no collective after init");
  offer_collective(collective_);
  const std::string line = "MPI: rank " + std::to_string(rank()) + " of " + std::to_string(size()) + " (" + reason +
                           ", " + library + ")";
  if (rank() == 0)
    log_info(line);
  else
    log_debug(line);
}

MpiSession::~MpiSession() {
  offer_collective(nullptr);
  api_->finalize();
}

void MpiSession::abort(int code) {
  api_->abort(code);
  std::_Exit(code);  // not reached
}

}  // namespace aacher::host
