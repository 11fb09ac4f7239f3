// libaacher_mpi.so: the "aacher.collective/1" host extension on MPI_COMM_WORLD (see aacher_mpi.h). The only
// file of the project that includes mpi.h; the host reaches it through dlopen.
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "aacher_mpi.h"

namespace {

aacher_collective g_collective{};
bool g_ready = false;

// MPI counts are int: larger buffers go in chunks of this many elements.
constexpr uint64_t kChunk = uint64_t(1) << 28;

// How a rank waits for the others (AACHER_MPI_WAIT): "spin" is MPI's own blocking call, which busy-polls; the
// default "backoff" polls a non-blocking call, first spinning for ~50 us, then sleeping 20 us..0.5 ms between
// polls, so a rank that waits for a slower one (a long env step, a descheduled process on a loaded or
// oversubscribed machine) leaves its core to the work.
bool g_spin = false;

int wait_for(MPI_Request &request) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  auto pause = std::chrono::microseconds(20);
  for (;;) {
    int done = 0;
    const int rc = MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (rc != MPI_SUCCESS || done) return rc;
    if (Clock::now() - t0 < std::chrono::microseconds(50)) continue;
    std::this_thread::sleep_for(pause);
    pause = std::min(pause * 2, std::chrono::microseconds(500));
  }
}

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
    int rc = MPI_SUCCESS;
    if (g_spin) {
      rc = MPI_Allreduce(MPI_IN_PLACE, data + at, count, type, MPI_SUM, MPI_COMM_WORLD);
    } else {
      MPI_Request request;
      rc = MPI_Iallreduce(MPI_IN_PLACE, data + at, count, type, MPI_SUM, MPI_COMM_WORLD, &request);
      if (rc == MPI_SUCCESS) rc = wait_for(request);
    }
    const aacher_status st = report(rc, call);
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
    int rc = MPI_SUCCESS;
    if (g_spin) {
      rc = MPI_Bcast(bytes + at, count, MPI_BYTE, 0, MPI_COMM_WORLD);
    } else {
      MPI_Request request;
      rc = MPI_Ibcast(bytes + at, count, MPI_BYTE, 0, MPI_COMM_WORLD, &request);
      if (rc == MPI_SUCCESS) rc = wait_for(request);
    }
    const aacher_status st = report(rc, "MPI_Bcast");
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
  const char *wait = std::getenv("AACHER_MPI_WAIT");
  if (wait && *wait && std::strcmp(wait, "spin") != 0 && std::strcmp(wait, "backoff") != 0) {
    if (error && error_len) std::snprintf(error, error_len, "AACHER_MPI_WAIT is '%s': use spin or backoff", wait);
    return 0;
  }
  g_spin = wait && std::strcmp(wait, "spin") == 0;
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
