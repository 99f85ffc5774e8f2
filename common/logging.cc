#include "common/logging.h"

#include <memory>

#include <spdlog/sinks/stdout_sinks.h>

namespace rackscan {

void InitLogging(const std::string& service_name, const std::string& level) {
  // Not registered by name, so calling this again (tests, tools) replaces the default logger cleanly.
  auto logger = std::make_shared<spdlog::logger>(service_name, std::make_shared<spdlog::sinks::stderr_sink_mt>());
  logger->set_pattern("%Y-%m-%dT%H:%M:%S.%eZ " + service_name + " %L %v", spdlog::pattern_time_type::utc);
  spdlog::level::level_enum parsed = spdlog::level::from_str(level);
  if (parsed == spdlog::level::off && level != "off") parsed = spdlog::level::info;
  logger->set_level(parsed);
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
}

bool IsLogLevelName(const std::string& level) {
  return level == "off" || spdlog::level::from_str(level) != spdlog::level::off;
}

}  // namespace rackscan
