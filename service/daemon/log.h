// Structured log lines of wingmand: one line per event on stderr,
//   ts=2026-12-15T07:40:00.123Z level=info event=session_open session=s1 image=640x480
// values with spaces or quotes are double-quoted. Thread-safe.
#ifndef WINGMAN_SERVICE_DAEMON_LOG_H_
#define WINGMAN_SERVICE_DAEMON_LOG_H_

#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>

#include "absl/status/statusor.h"

namespace wingman::daemon {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3, kOff = 4 };

// Parses "debug", "info", "warn", "error" or "off"; INVALID_ARGUMENT otherwise.
absl::StatusOr<LogLevel> ParseLogLevel(std::string_view name);

// Lines below this level are not written (default kInfo).
void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();

using LogField = std::pair<std::string_view, std::string>;

// Writes one line: the event name and key=value fields.
void Log(LogLevel level, std::string_view event, std::initializer_list<LogField> fields = {});

}  // namespace wingman::daemon

#endif  // WINGMAN_SERVICE_DAEMON_LOG_H_
