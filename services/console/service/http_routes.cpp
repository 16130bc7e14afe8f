#include "service/http_routes.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace semvs::console {
namespace {

namespace fs = std::filesystem;

HttpReply Text(int status, const std::string& body) { return {status, "text/plain; charset=utf-8", body + "\n"}; }

std::string ContentType(const fs::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".csv" || ext == ".txt" || ext == ".log") return "text/plain; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".js") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  return "application/octet-stream";
}

std::string PercentDecode(std::string_view s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out.push_back(static_cast<char>(std::stoi(std::string(s.substr(i + 1, 2)), nullptr, 16)));
      i += 2;
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

// Every run folder (newest first) with the HTML files in it.
HttpReply ListReports(const std::string& reports_dir) {
  nlohmann::json runs = nlohmann::json::array();
  std::error_code ec;
  std::vector<fs::directory_entry> dirs;
  for (const auto& e : fs::directory_iterator(reports_dir, ec))
    if (e.is_directory(ec)) dirs.push_back(e);
  std::sort(dirs.begin(), dirs.end(), [](const auto& a, const auto& b) {
    std::error_code e1, e2;
    return fs::last_write_time(a.path(), e1) > fs::last_write_time(b.path(), e2);
  });
  for (const auto& d : dirs) {
    nlohmann::json files = nlohmann::json::array();
    for (const auto& f : fs::directory_iterator(d.path(), ec))
      if (f.is_regular_file(ec)) files.push_back(f.path().filename().string());
    std::sort(files.begin(), files.end());
    const std::string name = d.path().filename().string();
    const bool has_index = fs::exists(d.path() / "index.html", ec);
    runs.push_back({{"name", name}, {"files", files},
                    {"report", has_index ? "/reports/" + name + "/index.html" : ""}});
  }
  return {200, "application/json", nlohmann::json{{"reports_dir", fs::absolute(reports_dir).string()}, {"runs", runs}}.dump()};
}

HttpReply ServeReportFile(const std::string& reports_dir, const std::string& rel) {
  std::error_code ec;
  const fs::path root = fs::weakly_canonical(fs::absolute(reports_dir), ec);
  if (ec) return Text(404, "no reports folder");
  const fs::path file = fs::weakly_canonical(root / rel, ec);
  const std::string r = root.string() + "/", f = file.string();
  if (ec || f.compare(0, r.size(), r) != 0) return Text(403, "outside the reports folder");
  if (!fs::is_regular_file(file, ec)) return Text(404, "not found");
  if (fs::file_size(file, ec) > 64u * 1024 * 1024) return Text(413, "file too large to serve");
  std::ifstream in(file, std::ios::binary);
  std::ostringstream body;
  body << in.rdbuf();
  return {200, ContentType(file), body.str()};
}

}  // namespace

HttpReply ServeHttp(const std::string& target, bool authorized, const std::string& reports_dir) {
  const std::string path = PercentDecode(std::string_view(target).substr(0, target.find('?')));
  if (path == "/" || path == "/index.html") {
    const WebAsset* a = FindWebAsset("index.html");
    return {200, a->content_type, std::string(reinterpret_cast<const char*>(a->data), a->size)};
  }
  if (path.size() > 1 && path.find('/', 1) == std::string::npos) {
    if (const WebAsset* a = FindWebAsset(path.substr(1)))
      return {200, a->content_type, std::string(reinterpret_cast<const char*>(a->data), a->size)};
  }
  const bool api = path == "/api/reports" || path.rfind("/reports/", 0) == 0;
  if (!api) return Text(404, "not found");
  if (!authorized) return Text(401, "access token required (?token=...)");
  if (path == "/api/reports") return ListReports(reports_dir);
  return ServeReportFile(reports_dir, path.substr(std::string("/reports/").size()));
}

}  // namespace semvs::console
