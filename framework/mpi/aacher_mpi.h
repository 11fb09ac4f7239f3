/* The host's private interface to libaacher_mpi.so (framework/mpi/collective_mpi.cpp), the one piece of the
 * project that links libmpi. The `aacher` binary dlopens it only when it runs under mpirun (or with --mpi), so a
 * plain `aacher train` needs no MPI runtime. Not part of the plugin ABI: host and library are built together.
 *
 * Exported symbol: `const aacher_mpi_api aacher_mpi_api_v1`. */
#ifndef AACHER_MPI_H
#define AACHER_MPI_H

#include <stddef.h>
#include <stdint.h>

#include "aacher/agent.h"

#ifdef __cplusplus
extern "C" {
#endif

#define AACHER_MPI_API_SYMBOL "aacher_mpi_api_v1"

typedef struct aacher_mpi_api {
  /* [main-thread] MPI_Init_thread (MPI_THREAD_SERIALIZED) on MPI_COMM_WORLD, errors returned, not fatal.
   * Returns 1, or 0 with a message in `error`. Called once. */
  int32_t (*init)(char *error, size_t error_len);
  /* The collective over MPI_COMM_WORLD; valid from a successful init() until finalize(). */
  const aacher_collective *(*collective)(void);
  /* [main-thread] MPI_Finalize. Every rank must call it (it may wait for the others). */
  void (*finalize)(void);
  /* [any thread] MPI_Abort(MPI_COMM_WORLD, code): ends every rank of the job; does not return. */
  void (*abort)(int32_t code);
} aacher_mpi_api;

#ifdef __cplusplus
}
#endif

#endif /* AACHER_MPI_H */
