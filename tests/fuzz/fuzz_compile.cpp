// libFuzzer target: parse_lens, compile_lens at degree 1-3 and a few rays (see fuzz_entry.h).
#include "fuzz_entry.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  polyopt::fuzz::compile_one(data, size);
  return 0;
}
