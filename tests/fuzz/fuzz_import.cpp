// libFuzzer target: the lens-file importers on the input (see fuzz_entry.h).
#include "fuzz_entry.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  polyopt::fuzz::import_one(data, size);
  return 0;
}
