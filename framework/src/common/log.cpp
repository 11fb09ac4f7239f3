#include "common/log.hpp"

#include <memory>
#include <mutex>
#include <stdexcept>

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

namespace aacher::host {
namespace {

std::mutex logger_mutex;

// The one logger; created on first use so plugins logging before init_logging() still get a line out.
std::shared_ptr<spdlog::logger> logger() {
  std::lock_guard<std::mutex> lock(logger_mutex);
  static std::shared_ptr<spdlog::logger> l;
  if (!l) {
    auto sink = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
    l = std::make_shared<spdlog::logger>("aacher", sink);
    l->set_pattern("%^[%l]%$ %v");
    l->set_level(spdlog::level::info);
  }
  return l;
}

}  // namespace

void init_logging(bool verbose) { logger()->set_level(verbose ? spdlog::level::debug : spdlog::level::info); }

void add_log_file(const std::string &path) {
  std::shared_ptr<spdlog::sinks::basic_file_sink_mt> sink;
  try {
    sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>(path, false);
  } catch (const spdlog::spdlog_ex &e) {
    throw std::runtime_error("cannot open log file '" + path + "': " + e.what());
  }
  sink->set_pattern("%Y-%m-%d %H:%M:%S.%e [%l] %v");
  auto l = logger();
  l->sinks().push_back(sink);  // spdlog does not guard sinks(): call before other threads log
  l->flush_on(spdlog::level::info);  // a killed run keeps its log up to its last line
}

void log_debug(const std::string &message) { logger()->debug("{}", message); }
void log_info(const std::string &message) { logger()->info("{}", message); }
void log_warn(const std::string &message) { logger()->warn("{}", message); }
void log_error(const std::string &message) { logger()->error("{}", message); }

void plugin_log(const aacher_host *, aacher_log_level level, const char *source, const char *message) {
  const char *src = source ? source : "plugin";
  const char *msg = message ? message : "";
  const spdlog::level::level_enum to = level == AACHER_LOG_DEBUG  ? spdlog::level::debug
                                      : level == AACHER_LOG_INFO ? spdlog::level::info
                                      : level == AACHER_LOG_WARN ? spdlog::level::warn
                                                                 : spdlog::level::err;
  logger()->log(to, "[{}] {}", src, msg);
}

}  // namespace aacher::host
