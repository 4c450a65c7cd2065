// Replays, through the fuzz targets' own entry points, every input a fuzzer once crashed on
// (tests/fuzz/regressions/<target>/) and the committed seeds, so a fixed bug stays fixed in the
// regular test suite without libFuzzer.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "fuzz_entry.h"

namespace {

namespace fs = std::filesystem;
using Entry = void (*)(const std::uint8_t*, std::size_t);

std::vector<fs::path> files_under(const fs::path& dir) {
  std::vector<fs::path> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename().string()[0] != '.') out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

std::size_t replay(const std::vector<fs::path>& dirs, Entry entry) {
  std::size_t n = 0;
  for (const fs::path& dir : dirs)
    for (const fs::path& file : files_under(dir)) {
      std::ifstream in(file, std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      INFO("input " << file.string());
      CHECK_NOTHROW(entry(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()));
      ++n;
    }
  return n;
}

const fs::path kFuzz = fs::path(POLYOPT_SOURCE_DIR) / "tests" / "fuzz";

}  // namespace

TEST_CASE("fuzz regressions: prescriptions", "[fuzz-regression]") {
  const std::size_t n = replay({kFuzz / "regressions" / "fuzz_prescription", fs::path(POLYOPT_SOURCE_DIR) / "lenses"},
                               polyopt::fuzz::prescription_one);
  CHECK(n > 0);
}

TEST_CASE("fuzz regressions: compiles", "[fuzz-regression]") {
  const std::size_t n = replay({kFuzz / "regressions" / "fuzz_compile", fs::path(POLYOPT_SOURCE_DIR) / "lenses"},
                               polyopt::fuzz::compile_one);
  CHECK(n > 0);
}

TEST_CASE("fuzz regressions: lens-file imports", "[fuzz-regression]") {
  const std::size_t n =
      replay({kFuzz / "regressions" / "fuzz_import", kFuzz / "seeds" / "import"}, polyopt::fuzz::import_one);
  CHECK(n > 0);
}

TEST_CASE("fuzz regressions: ray files", "[fuzz-regression]") {
  const std::size_t n =
      replay({kFuzz / "regressions" / "fuzz_rays_csv", kFuzz / "seeds" / "rays"}, polyopt::fuzz::rays_csv_one);
  CHECK(n > 0);
}

TEST_CASE("fuzz regressions: blobs", "[fuzz-regression]") {
  const std::size_t n =
      replay({kFuzz / "regressions" / "fuzz_blob", kFuzz / "seeds" / "blob"}, polyopt::fuzz::blob_one);
  CHECK(n > 0);
}

TEST_CASE("fuzz regressions: a ray file without newlines is refused in bounded memory", "[fuzz-regression]") {
  // Found by reasoning, not by the fuzzer (its inputs are small): a line is read whole, so a
  // multi-gigabyte file with no newline would have been read into memory at once.
  std::istringstream header_only(std::string(70000, '1'));
  CHECK_THROWS_WITH(polyopt::RayCsvReader(header_only, "rays.csv", 550),
                    "rays.csv:1: line longer than 65536 bytes: not a ray file");
  std::istringstream row("x,y,dx,dy\n0,0,0,0\n" + std::string(70000, ' ') + "\n");
  polyopt::RayCsvReader reader(row, "rays.csv", 550);
  polyopt::RayIn ray;
  CHECK(reader.next(ray));
  CHECK_THROWS_WITH(reader.next(ray), "rays.csv:3: line longer than 65536 bytes: not a ray file");
}
