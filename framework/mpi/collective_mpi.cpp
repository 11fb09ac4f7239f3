// libaacher_mpi.so: the "aacher.collective/1" host extension on MPI_COMM_WORLD (see aacher_mpi.h). The only
// file of the project that includes mpi.h; the host reaches it through dlopen.
#include <mpi.h>

#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "aacher_mpi.h"

namespace {

aacher_collective g_collective{};
bool g_ready = false;

// MPI counts are int: larger buffers go in chunks of this many elements.
constexpr uint64_t kChunk = uint64_t(1) << 28;

aacher_status report(int rc, const char *call) {
  if (rc == MPI_SUCCESS) return AACHER_OK;
  char text[MPI_MAX_ERROR_STRING] = {0};
  int len = 0;
  MPI_Error_string(rc, text, &len);
  std::fprintf(stderr, "aacher: rank %u of %u: %s failed: %s\n", g_collective.rank, g_collective.size, call, text);
  std::fflush(stderr);
  return AACHER_ERROR;
}

template <class T>
aacher_status allreduce_sum(const aacher_collective *self, T *data, uint64_t n, MPI_Datatype type, const char *call) {
  if (!g_ready || self != &g_collective) return AACHER_ERROR;
  if (n == 0) return AACHER_OK;
  if (!data) return AACHER_INVALID_ARGUMENT;
  for (uint64_t at = 0; at < n; at += kChunk) {
    const int count = int(n - at < kChunk ? n - at : kChunk);
    const aacher_status st = report(MPI_Allreduce(MPI_IN_PLACE, data + at, count, type, MPI_SUM, MPI_COMM_WORLD), call);
    if (st != AACHER_OK) return st;
  }
  return AACHER_OK;
}

aacher_status allreduce_f32(const aacher_collective *self, float *data, uint64_t n) {
  return allreduce_sum(self, data, n, MPI_FLOAT, "MPI_Allreduce(float)");
}

aacher_status allreduce_f64(const aacher_collective *self, double *data, uint64_t n) {
  return allreduce_sum(self, data, n, MPI_DOUBLE, "MPI_Allreduce(double)");
}

aacher_status broadcast(const aacher_collective *self, void *data, uint64_t n) {
  if (!g_ready || self != &g_collective) return AACHER_ERROR;
  if (n == 0) return AACHER_OK;
  if (!data) return AACHER_INVALID_ARGUMENT;
  auto *bytes = static_cast<unsigned char *>(data);
  for (uint64_t at = 0; at < n; at += kChunk) {
    const int count = int(n - at < kChunk ? n - at : kChunk);
    const aacher_status st = report(MPI_Bcast(bytes + at, count, MPI_BYTE, 0, MPI_COMM_WORLD), "MPI_Bcast");
    if (st != AACHER_OK) return st;
  }
  return AACHER_OK;
}

int32_t init(char *error, size_t error_len) {
  auto fail = [&](const char *what, int rc) {
    char text[MPI_MAX_ERROR_STRING] = {0};
    int len = 0;
    if (rc != MPI_SUCCESS) MPI_Error_string(rc, text, &len);
    if (error && error_len) std::snprintf(error, error_len, "%s%s%s", what, text[0] ? ": " : "", text);
    return 0;
  };
  if (g_ready) return 1;
  int already = 0;
  MPI_Initialized(&already);
  int provided = 0;
  // SERIALIZED: the agent may call the collective from any one thread at a time.
  if (!already) {
    const int rc = MPI_Init_thread(nullptr, nullptr, MPI_THREAD_SERIALIZED, &provided);
    if (rc != MPI_SUCCESS) return fail("MPI_Init_thread failed", rc);
  } else {
    MPI_Query_thread(&provided);
  }
  if (provided < MPI_THREAD_SERIALIZED) return fail("the MPI library does not provide MPI_THREAD_SERIALIZED", MPI_SUCCESS);
  // Errors come back as codes, so the host can name the rank and the call before it stops the job.
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
  int rank = 0, size = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  g_collective.rank = uint32_t(rank);
  g_collective.size = uint32_t(size);
  g_collective.allreduce_sum_f32 = allreduce_f32;
  g_collective.allreduce_sum_f64 = allreduce_f64;
  g_collective.broadcast = broadcast;
  g_collective.collective_data = nullptr;
  g_ready = true;
  return 1;
}

const aacher_collective *collective() { return g_ready ? &g_collective : nullptr; }

void finalize() {
  if (!g_ready) return;
  g_ready = false;
  int done = 0;
  MPI_Finalized(&done);
  if (!done) MPI_Finalize();
}

void abort_job(int32_t code) {
  MPI_Abort(MPI_COMM_WORLD, code == 0 ? 1 : code);
  std::_Exit(code == 0 ? 1 : code);  // MPI_Abort should not return
}

}  // namespace

extern "C" __attribute__((visibility("default"))) const aacher_mpi_api aacher_mpi_api_v1 = {init, collective, finalize,
                                                                                              abort_job};
