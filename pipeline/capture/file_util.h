// Small file helpers shared by the capture readers and writers. Writers go through a temp
// file in the same folder and rename, so a reader never sees a half-written file.
#pragma once
#include <string>
#include <string_view>

#include "runtime/result.h"

namespace pomona {

Result<std::string> ReadTextFile(const std::string& path);
// The whole file in a buffer of the calling thread's, reused by its next call (valid until then):
// no zero fill and, once the buffer has grown, no fresh pages to fault in (a capture's two PNGs
// are ~6 MB a capture).
Result<std::string_view> ReadFileReused(const std::string& path);
Status WriteFileAtomic(const std::string& path, const std::string& bytes);
// A unique sibling name for temp output: "<path>.tmp-<pid>-<counter>".
std::string TempSibling(const std::string& path);

}  // namespace pomona
