// pomona: associates apple fruitlets across days. Each subcommand lives in cmd_<name>.cpp.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>
#include <exception>

#include "runtime/heap_policy.h"
#include "runtime/validation_count.h"
#include "tools/pomona/command.h"

namespace pomona::cli {
std::vector<Command>& Registry() {
  static std::vector<Command> r;
  return r;
}
}  // namespace pomona::cli

namespace {
// The help to stdout when asked for (--help), to stderr when the command line was bad.
void PrintHelp(FILE* to = stdout) {
  std::fprintf(to,
      "pomona %s: track apple fruitlets across days from stereo captures (Vulkan compute)\n\n"
      "usage: pomona <command> [options]   (pomona <command> --help for its options)\n\ncommands:\n",
      POMONA_VERSION);
  auto cmds = pomona::cli::Registry();
  std::sort(cmds.begin(), cmds.end(), [](const auto& a, const auto& b) { return std::strcmp(a.name, b.name) < 0; });
  for (const auto& c : cmds) std::fprintf(to, "  %-18s %s\n", c.name, c.summary);
  std::fprintf(to,
      "\noptions of every command:\n"
      "  --device <index|name>       the device to run on (`pomona devices`; cpu-native: the native CPU backend)\n"
      "\nenvironment:\n"
      "  POMONA_DEVICE=<index|name>  the same as --device\n"
      "  POMONA_VALIDATION=1         enable the Khronos validation layer; any message is an error (exit 70)\n"
      "\nexit codes: 0 done, 1 bad input or failed run, 2 no usable device, 64 bad command line,\n"
      "            70 validation messages, 128+n stopped by signal n\n");
}
}  // namespace

int main(int argc, char** argv) {
  pomona::KeepHeapInProcess();  // runtime/heap_policy.h
  if (argc < 2) {
    PrintHelp(stderr);
    return pomona::cli::kExitUsage;
  }
  if (!std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") || !std::strcmp(argv[1], "help")) {
    PrintHelp();
    return 0;
  }
  if (!std::strcmp(argv[1], "--version") || !std::strcmp(argv[1], "-V")) {
    std::printf("pomona %s\n", POMONA_VERSION);
    return 0;
  }
  for (const auto& c : pomona::cli::Registry()) {
    if (std::strcmp(c.name, argv[1]) != 0) continue;
    std::vector<std::string> args(argv + 2, argv + argc);
    // --device NAME (any command): the device every context of this process picks, as
    // POMONA_DEVICE does; taken out before the command reads its own options.
    for (size_t i = 0; i < args.size(); ++i) {
      if (args[i] != "--device") continue;
      if (i + 1 >= args.size()) {
        std::fprintf(stderr, "pomona %s: --device needs a device index or name (see `pomona devices`)\n", c.name);
        return pomona::cli::kExitUsage;
      }
      setenv("POMONA_DEVICE", args[i + 1].c_str(), 1);
      args.erase(args.begin() + long(i), args.begin() + long(i) + 2);
      --i;
    }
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
