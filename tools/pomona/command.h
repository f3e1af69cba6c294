// The pomona CLI is a set of subcommands, one file each (cmd_<name>.cpp), each registering
// itself with POMONA_COMMAND. main.cpp dispatches on argv[1].
#pragma once
#include <string>
#include <vector>

#include "runtime/result.h"

namespace pomona::cli {

using CommandFn = int (*)(const std::vector<std::string>& args);  // args exclude the command name

struct Command {
  const char* name;
  const char* summary;  // one line for `pomona --help`
  CommandFn run;
};

std::vector<Command>& Registry();

struct Registrar {
  Registrar(const char* name, const char* summary, CommandFn fn) { Registry().push_back({name, summary, fn}); }
};

// Exit codes shared by every command.
constexpr int kExitOk = 0;
constexpr int kExitError = 1;     // bad input, failed run: one line on stderr names file and problem
constexpr int kExitNoDevice = 2;  // no usable Vulkan device
constexpr int kExitUsage = 64;    // bad command line
constexpr int kExitValidation = 70;  // the run caused Vulkan validation messages (POMONA_VALIDATION on): a defect

// kExitNoDevice for an error coded ErrorCode::kNoDevice, kExitError otherwise.
inline int ExitCodeFor(ErrorCode code) { return code == ErrorCode::kNoDevice ? kExitNoDevice : kExitError; }
// The same for an error that reached here as its line only (the runtime's "no Vulkan device found").
inline int ExitCodeFor(const std::string& error) {
  return error.rfind("no Vulkan device found", 0) == 0 ? kExitNoDevice : kExitError;
}

}  // namespace pomona::cli

#define POMONA_COMMAND(name, summary, fn) \
  static ::pomona::cli::Registrar POMONA_CMD_CONCAT(pomona_command_registrar_, __LINE__)(name, summary, fn)
#define POMONA_CMD_CONCAT_(a, b) a##b
#define POMONA_CMD_CONCAT(a, b) POMONA_CMD_CONCAT_(a, b)
