#include "hannibal/cluster/process.hpp"

#include <unistd.h>

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

namespace hannibal::cluster {

std::shared_ptr<spdlog::logger> make_process_logger(const std::string& name,
                                                    const std::filesystem::path& run_dir) {
  std::vector<spdlog::sink_ptr> sinks;
  // Under the launcher stderr is the log file itself: a console sink would write twice.
  if (isatty(STDERR_FILENO) != 0) {
    auto console = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
    console->set_level(spdlog::level::warn);
    sinks.push_back(console);
  }
  if (!run_dir.empty()) {
    std::filesystem::create_directories(run_dir / "logs");
    auto file = std::make_shared<spdlog::sinks::basic_file_sink_mt>(
        (run_dir / "logs" / (name + ".log")).string(), false);
    file->set_level(spdlog::level::debug);
    sinks.push_back(file);
  }
  auto logger = std::make_shared<spdlog::logger>(name, sinks.begin(), sinks.end());
  logger->set_level(spdlog::level::debug);
  logger->set_pattern("%Y-%m-%dT%H:%M:%S.%e [%n] %^%l%$ %v");
  // A handful of info lines per run: each written at once, so a killed process leaves them.
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
  spdlog::flush_every(std::chrono::seconds(1));
  return logger;
}

StatusPublisher::StatusPublisher(const transport::Participant& participant, std::uint8_t node)
    : topic_(participant, topics::status(), transport::qos::status()),
      writer_(participant, topic_, transport::qos::status()) {
  sample_.node = node;
}

void StatusPublisher::publish(hannibal_msg_Health health, double sim_time) noexcept {
  sample_.health = health;
  sample_.sim_time = sim_time;
  const dds_return_t rc = writer_.write(sample_);
  if (rc < 0) spdlog::warn("status write failed: {}", transport::dds_error_text(rc));
}

}  // namespace hannibal::cluster
