// docs/<service>.md carries each service's option table between
// `<!-- options:begin -->` and `<!-- options:end -->`; this test fails when
// the page and the code disagree. `SEMVS_UPDATE_DOCS=1` rewrites the pages.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "semvs/common/option_table.h"

namespace semvs {
std::vector<OptionDoc> AllOptionDocs();
namespace {

constexpr const char* kBegin = "<!-- options:begin -->\n";
constexpr const char* kEnd = "<!-- options:end -->";

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Options, EveryServiceRegistersATable) {
  const auto docs = AllOptionDocs();
  EXPECT_GE(docs.size(), 1u);
  for (const auto& d : docs) EXPECT_NE(d.markdown.find("| option |"), std::string::npos) << d.service;
}

TEST(Options, DocsPagesCarryTheTablesOfTheCode) {
  // A page may carry several services' tables (in registration order).
  std::map<std::string, std::string> wanted;
  for (const auto& d : AllOptionDocs()) wanted[d.doc_path] += d.markdown;
  const bool update = std::getenv("SEMVS_UPDATE_DOCS") != nullptr;
  for (const auto& [page, md] : wanted) {
    const std::string path = SourceRoot() + "/" + page;
    std::string text = ReadFile(path);
    const size_t b = text.find(kBegin);
    const size_t e = text.find(kEnd);
    ASSERT_TRUE(b != std::string::npos && e != std::string::npos && e > b)
        << path << " has no " << kBegin << "..." << kEnd << " block";
    const size_t from = b + std::string(kBegin).size();
    const std::string have = text.substr(from, e - from);
    if (update && have != md) {
      text.replace(from, e - from, md);
      std::ofstream(path) << text;
      continue;
    }
    EXPECT_EQ(have, md) << path << " disagrees with the code's option table; run "
                        << "SEMVS_UPDATE_DOCS=1 ctest -R Options.DocsPages to rewrite it";
  }
}

}  // namespace
}  // namespace semvs
