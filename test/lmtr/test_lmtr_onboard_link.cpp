// The onboard binary decodes LMTR with Eigen only: neither it nor any library it loads is a
// training library (torch, c10, python). Checked on the built stride_onboard with readelf (its
// own NEEDED entries) and ldd (everything the loader resolves, transitively).
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <string>
#include <vector>

namespace {

std::string run(const std::string& cmd) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return out;
  std::array<char, 4096> buf;
  while (fgets(buf.data(), static_cast<int>(buf.size()), p)) out += buf.data();
  pclose(p);
  return out;
}

const std::vector<std::string> kTrainingLibraries = {"libtorch", "libc10", "libpython", "libshm", "libgomp-torch",
                                                     "caffe2"};

}  // namespace

TEST(LmtrOnboardLink, OnboardBinaryDoesNotLinkTheTrainingLibrary) {
  const std::string bin = std::string(STRIDE_BINARY_DIR) + "/bin/stride_onboard";
  const std::string needed = run("readelf -d '" + bin + "' 2>&1");
  ASSERT_NE(needed.find("(NEEDED)"), std::string::npos) << "readelf found no dynamic section in " << bin << ":\n" << needed;
  // The check sees real dependencies (so an empty or failed listing cannot pass as clean).
  EXPECT_NE(needed.find("libstdc++"), std::string::npos) << needed;
  const std::string resolved = run("ldd '" + bin + "' 2>&1");
  ASSERT_NE(resolved.find("libc.so"), std::string::npos) << resolved;
  for (const std::string& lib : kTrainingLibraries) {
    EXPECT_EQ(needed.find(lib), std::string::npos) << bin << " links " << lib << ":\n" << needed;
    EXPECT_EQ(resolved.find(lib), std::string::npos) << bin << " loads " << lib << ":\n" << resolved;
  }
}
