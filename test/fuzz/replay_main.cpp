// Corpus replayer for the normal (g++) build: runs a fuzz target's
// LLVMFuzzerTestOneInput over every file of the directories (or files) given, so each
// checked-in seed and every crash the fuzzers ever found stays a regression test
// without clang. Exit 0 when all inputs ran; a property violation aborts.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {
int run_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "replay: cannot read %s\n", p.c_str());
    return 1;
  }
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // A fresh heap copy of exactly the file's size, as libFuzzer passes it.
  std::vector<std::uint8_t> buf(bytes.begin(), bytes.end());
  (void)LLVMFuzzerTestOneInput(buf.data(), buf.size());
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  std::size_t ran = 0;
  int bad = 0;
  for (int i = 1; i < argc; ++i) {
    const std::filesystem::path arg(argv[i]);
    if (std::filesystem::is_directory(arg)) {
      for (const auto& e : std::filesystem::directory_iterator(arg)) {
        if (!e.is_regular_file()) continue;
        bad += run_file(e.path());
        ++ran;
      }
    } else {
      bad += run_file(arg);
      ++ran;
    }
  }
  std::printf("replay: %zu inputs, %d unreadable\n", ran, bad);
  // An empty corpus means the test proves nothing: fail rather than pass vacuously.
  return (ran == 0 || bad != 0) ? 1 : 0;
}
