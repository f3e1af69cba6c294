#include "tests/harness.h"

#include <cstring>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

namespace pomona::test {

ContextOptions VulkanOptions() {
  ContextOptions o;
  o.vulkan = true;
  return o;
}

std::shared_ptr<Context> SharedContext() {
  static std::shared_ptr<Context> ctx = [] {
    auto r = Context::Create(VulkanOptions());
    if (!r.ok()) {
      std::fprintf(stderr, "cannot create a Vulkan context: %s\n", r.error().c_str());
      std::exit(2);
    }
    return r.value();
  }();
  return ctx;
}

namespace {
std::shared_ptr<Context> VulkanContextWith(ContextOptions o) {
  auto r = Context::Create(o);
  if (!r.ok()) {
    std::fprintf(stderr, "cannot create a Vulkan context: %s\n", r.error().c_str());
    std::exit(2);
  }
  return r.value();
}
}  // namespace

std::shared_ptr<Context> SmallRangeContext(uint64_t range_bytes) {
  ContextOptions o = VulkanOptions();
  o.storage_range_limit = range_bytes;
  return VulkanContextWith(o);
}

std::shared_ptr<Context> StorageReadsContext() {
  ContextOptions o = VulkanOptions();
  o.texel_element_limit = 65536;
  return VulkanContextWith(o);
}

namespace {
// The native backend on 2 threads whatever the machine, precision fixed whatever
// $POMONA_PRECISION says (the op tests' tolerances are fp32's unless a test asks for bf16).
std::shared_ptr<Context> MakeNativeContext(int bf16) {
  ContextOptions o;
  o.device = Context::kNativeName;
  o.threads = 2;
  o.bf16 = bf16;
  return Context::Create(o).value();
}
}  // namespace

std::shared_ptr<Context> NativeContext() {
  static std::shared_ptr<Context> ctx = MakeNativeContext(0);
  return ctx;
}

std::shared_ptr<Context> NativeBf16Context() {
  static std::shared_ptr<Context> ctx = [] {
    auto c = MakeNativeContext(1);
    return c->bf16() ? c : nullptr;
  }();
  return ctx;
}

std::vector<float> RoundToBf16(std::vector<float> x) {
  for (float& v : x) {
    uint32_t u;
    std::memcpy(&u, &v, 4);
    u = (u + 0x7fffu + ((u >> 16) & 1u)) & 0xffff0000u;
    std::memcpy(&v, &u, 4);
  }
  return x;
}

std::shared_ptr<Context> OtherScheduleContext() {
  static std::shared_ptr<Context> ctx = [] {
    ContextOptions o = VulkanOptions();
    o.gpu_schedule = SharedContext()->gpu_schedule() ? 0 : 1;
    return VulkanContextWith(o);
  }();
  return ctx;
}

void DeviceTest::ForEachBackend(const std::function<void()>& body, bool other_schedules) {
  const auto vulkan = ctx;
  std::vector<std::shared_ptr<Context>> backends = {vulkan, NativeContext()};
  if (other_schedules) backends.insert(backends.begin() + 1, OtherScheduleContext());
  for (const auto& c : backends) {
    SCOPED_TRACE("backend: " + c->caps().name +
                 (c->native() ? std::string() : c->gpu_schedule() ? " (GPU schedules)" : " (CPU-driver schedules)"));
    ctx = c;
    body();
  }
  ctx = vulkan;
}

void DeviceTest::SetUp() {
  ctx = SharedContext();
  ctx->clear_validation_messages();
  OtherScheduleContext()->clear_validation_messages();
}

void DeviceTest::TearDown() {
  for (const auto& c : {ctx, OtherScheduleContext()}) {
    auto msgs = c->validation_messages();
    EXPECT_TRUE(msgs.empty()) << msgs.size() << " validation message(s); first: " << (msgs.empty() ? "" : msgs[0]);
  }
}

uint64_t FreshSeed() {
  if (const char* s = std::getenv("POMONA_TEST_SEED")) return std::strtoull(s, nullptr, 10);
  static uint64_t counter = 0;
  const uint64_t seed = static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()) + counter++;
  ::testing::Test::RecordProperty("seed", std::to_string(seed));
  return seed;
}

std::vector<float> Random(size_t n, uint64_t seed, float lo, float hi) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> d(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

std::unique_ptr<Buffer> PoisonedBuffer(const std::shared_ptr<Context>& ctx, size_t floats) {
  auto b = Buffer::Create(ctx, floats * 4).value();
  b->Fill(kPoison).value();
  return b;
}

std::unique_ptr<Buffer> Upload(const std::shared_ptr<Context>& ctx, const std::vector<float>& v) {
  auto b = Buffer::Create(ctx, v.size() * 4).value();
  b->Upload(v).value();
  return b;
}

std::vector<float> Download(const Buffer& b, size_t floats) { return b.Read<float>(floats).value(); }

double RelError(const std::vector<float>& out, const std::vector<float>& ref) {
  if (out.size() != ref.size()) return INFINITY;
  long double num = 0, den = 0;
  for (size_t i = 0; i < out.size(); ++i) {
    if (std::isnan(out[i])) return NAN;
    const long double d = static_cast<long double>(out[i]) - ref[i];
    num += d * d;
    den += static_cast<long double>(ref[i]) * ref[i];
  }
  if (den == 0) return num == 0 ? 0.0 : INFINITY;
  return static_cast<double>(std::sqrt(num / den));
}

::testing::AssertionResult ErrorWithin(double err, double tol) {
  if (const char* log = std::getenv("POMONA_MARGIN_LOG")) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    char line[512];
    const int n = std::snprintf(line, sizeof line, "%s.%s\t%.3e\t%.3e\n", info ? info->test_suite_name() : "?",
                                info ? info->name() : "?", err, tol);
    // One write per line with O_APPEND: parallel test processes never interleave a line.
    const int fd = ::open(log, O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      if (::write(fd, line, static_cast<size_t>(n)) != n) std::perror(log);
      ::close(fd);
    }
  }
  if (err < tol) return ::testing::AssertionSuccess() << "relative error " << err << " < " << tol;
  return ::testing::AssertionFailure() << "relative error " << err << " is not below the tolerance " << tol;
}

::testing::AssertionResult WithinRel(const std::vector<float>& out, const std::vector<float>& ref, double tol) {
  return ErrorWithin(RelError(out, ref), tol);
}

int Sh(const std::string& cmd) { return WEXITSTATUS(std::system(cmd.c_str())); }

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::optional<std::string> DataDir() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("POMONA_DATA")) {
    if (fs::is_directory(env)) return std::string(env);
    return std::nullopt;
  }
  // ../shared/data beside the source tree: found from the test binary (BUILD/tests/x, the build
  // folder inside or beside the source tree), nothing compiled in.
  for (const auto& root : Ancestors(4)) {
    const fs::path p = root / "shared" / "data";
    if (fs::is_directory(p)) return fs::weakly_canonical(p).string();
  }
  return std::nullopt;
}

std::vector<std::filesystem::path> Ancestors(int levels) {
  std::vector<std::filesystem::path> out;
  std::error_code ec;
  auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return out;
  for (int i = 0; i < levels && p.has_parent_path() && p.parent_path() != p; ++i) out.push_back(p = p.parent_path());
  return out;
}

std::optional<std::string> SourceDir() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("POMONA_SOURCE_DIR"); env && *env) return std::string(env);
  for (const auto& root : Ancestors(4))
    if (fs::exists(root / "tools" / "train" / "model.py") && fs::exists(root / "tests" / "harness.h"))
      return root.string();
  return std::nullopt;
}

bool PeersRequired() {
  const char* e = std::getenv("POMONA_REQUIRE_PEERS");
  return e && *e && std::string(e) != "0";
}

}  // namespace pomona::test
