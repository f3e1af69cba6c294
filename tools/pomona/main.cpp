// pomona: associates apple fruitlets across days. Each subcommand lives in cmd_<name>.cpp.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <exception>

#include "runtime/validation_count.h"
#include "tools/pomona/command.h"

namespace pomona::cli {
std::vector<Command>& Registry() {
  static std::vector<Command> r;
  return r;
}
}  // namespace pomona::cli

namespace {
void PrintHelp() {
  std::printf(
      "pomona %s: track apple fruitlets across days from stereo captures (Vulkan compute)\n\n"
      "usage: pomona <command> [options]   (pomona <command> --help for its options)\n\ncommands:\n",
      POMONA_VERSION);
  auto cmds = pomona::cli::Registry();
  std::sort(cmds.begin(), cmds.end(), [](const auto& a, const auto& b) { return std::strcmp(a.name, b.name) < 0; });
  for (const auto& c : cmds) std::printf("  %-18s %s\n", c.name, c.summary);
  std::printf(
      "\nenvironment:\n"
      "  POMONA_DEVICE=<index|name>  use this Vulkan device (see `pomona devices`)\n"
      "  POMONA_VALIDATION=1         enable the Khronos validation layer; any message is an error\n");
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") || !std::strcmp(argv[1], "help")) {
    PrintHelp();
    return argc < 2 ? pomona::cli::kExitUsage : 0;
  }
  if (!std::strcmp(argv[1], "--version") || !std::strcmp(argv[1], "-V")) {
    std::printf("pomona %s\n", POMONA_VERSION);
    return 0;
  }
  for (const auto& c : pomona::cli::Registry()) {
    if (std::strcmp(c.name, argv[1]) != 0) continue;
    std::vector<std::string> args(argv + 2, argv + argc);
    int rc;
    try {
      rc = c.run(args);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "pomona %s: %s\n", c.name, e.what());
      rc = pomona::cli::kExitError;
    }
    if (const uint64_t n = pomona::ProcessValidationMessages()) {
      std::fprintf(stderr, "pomona %s: %llu Vulkan validation message(s) above: a defect in Pomona (exit %d)\n", c.name,
                   static_cast<unsigned long long>(n), pomona::cli::kExitValidation);
      rc = pomona::cli::kExitValidation;
    }
    return rc;
  }
  std::fprintf(stderr, "pomona: unknown command '%s' (see pomona --help)\n", argv[1]);
  return pomona::cli::kExitUsage;
}
