// Runs one embedded kernel through the installed library and checks the result; with a model
// path (the installed share/pomona/models/pomona_assoc.safetensors), also loads that model,
// which needs the installed shared shape encoder file beside it.
#include <cstdio>
#include <vector>

#include "kernels/add.h"
#include "pipeline/matcher/matcher.h"

int main(int argc, char** argv) {
  auto ctx = pomona::Context::Create();
  if (!ctx.ok()) {
    std::fprintf(stderr, "%s\n", ctx.error().c_str());
    return 2;
  }
  std::vector<float> a = {1, 2, 3}, b = {10, 20, 30};
  auto da = pomona::Buffer::FromHost<float>(*ctx, a).value(), db = pomona::Buffer::FromHost<float>(*ctx, b).value();
  auto out = pomona::Buffer::Create(*ctx, 12).value();
  auto op = pomona::Add::Create(*ctx).value();
  auto s = pomona::Stream::Create(*ctx).value();
  if (!op.Record(*s, *da, *db, *out, 3).ok()) return 1;
  s->Run().value();
  auto r = out->Read<float>(3).value();
  std::printf("%g %g %g\n", r[0], r[1], r[2]);
  if (!(r[0] == 11 && r[1] == 22 && r[2] == 33)) return 1;
  if (argc > 1) {
    auto m = pomona::Matcher::Load(*ctx, argv[1]);
    if (!m.ok()) {
      std::fprintf(stderr, "%s\n", m.error().c_str());
      return 1;
    }
    std::printf("loaded %s\n", argv[1]);
  }
  return 0;
}
