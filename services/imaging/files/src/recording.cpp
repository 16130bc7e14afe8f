#include "semvs/imaging/recording.h"

#include "semvs/common/option_table.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "semvs/common/image_file.h"
#include "semvs/common/yaml_options.h"

namespace semvs::imaging {
namespace fs = std::filesystem;
namespace {

const char* const kPoseColumns[] = {"x_um", "y_um", "z_um", "rx_rad", "ry_rad", "rz_rad"};

bool IsImageFile(const fs::path& p) {
  static const std::set<std::string> kExt = {".png", ".tif", ".tiff", ".pgm", ".pnm", ".ppm", ".bmp", ".jpg", ".jpeg"};
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return kExt.count(e) > 0;
}

// Decodes an image as 8- or 16-bit grey (colour → grey); refuses other depths.
Result<cv::Mat> Decode(const std::string& path) {
  Result<cv::Mat> read = ReadImageFile(path, cv::IMREAD_UNCHANGED);
  if (!read.ok()) return read.status();
  cv::Mat m = std::move(*read);
  if (m.depth() != CV_8U && m.depth() != CV_16U)
    return InvalidInput(path + ": pixel depth is not 8 or 16 bit (only mono8/mono16 frames)");
  if (m.channels() == 3) cv::cvtColor(m, m, cv::COLOR_BGR2GRAY);
  else if (m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2GRAY);
  else if (m.channels() != 1) return InvalidInput(path + ": " + std::to_string(m.channels()) + " channels");
  return m;
}

Result<double> Number(const std::string& text, const std::string& where) {
  try {
    size_t used = 0;
    const double v = std::stod(text, &used);
    if (used != text.size() || !std::isfinite(v)) throw std::invalid_argument(text);
    return v;
  } catch (const std::exception&) {
    return InvalidInput(where + ": '" + text + "' is not a number");
  }
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream in(line);
  std::string cell;
  while (std::getline(in, cell, ',')) {
    cell.erase(0, cell.find_first_not_of(" \t\r"));
    cell.erase(cell.find_last_not_of(" \t\r") + 1);
    out.push_back(cell);
  }
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

// A recorded working distance or magnification is finite and > 0, a pose
// finite (a sidecar's .nan, -1 or 0 reached the published frames: fuzz
// target recording).
Status CheckRecordedValues(const RecordedFrame& f, const std::string& where) {
  if (f.wd_mm && !(std::isfinite(*f.wd_mm) && *f.wd_mm > 0))
    return InvalidInput(where + ": wd_mm must be finite and > 0, not " + std::to_string(*f.wd_mm));
  if (f.magnification && !(std::isfinite(*f.magnification) && *f.magnification > 0))
    return InvalidInput(where + ": magnification must be finite and > 0, not " + std::to_string(*f.magnification));
  if (f.pose && !f.pose->AllFinite()) return InvalidInput(where + ": the pose must be finite");
  return Status::Ok();
}

// Reads one CSV row into `f` given the header's column names.
Status ReadCsvRow(const std::vector<std::string>& header, const std::vector<std::string>& cells,
                  const std::string& where, RecordedFrame* f) {
  if (cells.size() != header.size())
    return InvalidInput(where + ": " + std::to_string(cells.size()) + " fields, the header has " +
                        std::to_string(header.size()));
  Pose6 pose;
  bool has_pose = false;
  for (size_t c = 0; c < header.size(); ++c) {
    const std::string& col = header[c];
    if (col == "file") {
      f->file = cells[c];
      continue;
    }
    Result<double> v = Number(cells[c], where + ", column " + col);
    if (!v.ok()) return v.status();
    if (col == "wd_mm") f->wd_mm = *v;
    else if (col == "magnification") f->magnification = *v;
    else {
      has_pose = true;
      double* slots[] = {&pose.x_um, &pose.y_um, &pose.z_um, &pose.rx_rad, &pose.ry_rad, &pose.rz_rad};
      for (int k = 0; k < 6; ++k)
        if (col == kPoseColumns[k]) *slots[k] = *v;
    }
  }
  if (f->file.empty()) return InvalidInput(where + ": empty file name");
  if (has_pose) f->pose = pose;
  return CheckRecordedValues(*f, where);
}

Status CheckCsvHeader(const std::vector<std::string>& header, const std::string& where) {
  std::set<std::string> seen;
  int pose_columns = 0;
  for (const auto& col : header) {
    if (!seen.insert(col).second) return InvalidInput(where + ": column '" + col + "' twice");
    const bool pose = std::find(std::begin(kPoseColumns), std::end(kPoseColumns), col) != std::end(kPoseColumns);
    pose_columns += pose;
    if (!pose && col != "file" && col != "wd_mm" && col != "magnification")
      return InvalidInput(where + ": unknown column '" + col +
                          "' (known: file, wd_mm, magnification, x_um, y_um, z_um, rx_rad, ry_rad, rz_rad)");
  }
  if (!seen.count("file")) return InvalidInput(where + ": no 'file' column");
  if (pose_columns != 0 && pose_columns != 6)
    return InvalidInput(where + ": a pose needs all six columns x_um, y_um, z_um, rx_rad, ry_rad, rz_rad");
  return Status::Ok();
}

Result<std::vector<RecordedFrame>> ReadCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) return InvalidInput(path + ": cannot open the sidecar");
  std::vector<std::string> header;
  std::vector<RecordedFrame> rows;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
    const std::string where = path + ":" + std::to_string(n);
    const std::vector<std::string> cells = SplitCsv(line);
    if (header.empty()) {
      if (Status s = CheckCsvHeader(cells, where); !s.ok()) return s;
      header = cells;
      continue;
    }
    RecordedFrame f;
    if (Status s = ReadCsvRow(header, cells, where, &f); !s.ok()) return s;
    rows.push_back(std::move(f));
  }
  if (header.empty()) return InvalidInput(path + ": empty sidecar (no header row)");
  return rows;
}

Result<RecordedFrame> ReadYamlFrame(const YAML::Node& n, const std::string& where) {
  RecordedFrame f;
  try {
    RejectUnknownKeys(n, {"file", "wd_mm", "magnification", "pose"}, where);
    ReadOpt(n, "file", &f.file);
    if (n["wd_mm"]) f.wd_mm = n["wd_mm"].as<double>();
    if (n["magnification"]) f.magnification = n["magnification"].as<double>();
    if (n["pose"]) {
      const YAML::Node p = n["pose"];
      RejectUnknownKeys(p, {"x_um", "y_um", "z_um", "rx_rad", "ry_rad", "rz_rad"}, where + ": pose");
      Pose6 pose;
      double* slots[] = {&pose.x_um, &pose.y_um, &pose.z_um, &pose.rx_rad, &pose.ry_rad, &pose.rz_rad};
      for (int k = 0; k < 6; ++k) {
        if (!p[kPoseColumns[k]]) return InvalidInput(where + ": pose lacks " + kPoseColumns[k]);
        *slots[k] = p[kPoseColumns[k]].as<double>();
      }
      f.pose = pose;
    }
  } catch (const YAML::Exception& e) {
    return InvalidInput(where + ": " + e.what());
  } catch (const InputError& e) {
    return InvalidInput(e.what());
  }
  if (f.file.empty()) return InvalidInput(where + ": no file");
  if (Status s = CheckRecordedValues(f, where); !s.ok()) return s;
  return f;
}

Result<std::vector<RecordedFrame>> ReadYaml(const std::string& path, double* pixel_size_um) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    return InvalidInput(path + ": " + e.what());
  }
  if (!root.IsMap() || !root["frames"] || !root["frames"].IsSequence())
    return InvalidInput(path + ": expected a map with a 'frames' list");
  for (const auto& kv : root) {
    const std::string k = kv.first.IsScalar() ? kv.first.Scalar() : YAML::Dump(kv.first);
    if (k != "frames" && k != "pixel_size_um") return InvalidInput(path + ": unknown key '" + k + "'");
  }
  if (root["pixel_size_um"]) {
    // Outside ReadYamlFrame's try: a bad value threw YAML::TypedBadConversion out of Load (fuzz target recording).
    try {
      *pixel_size_um = root["pixel_size_um"].as<double>();
    } catch (const YAML::Exception& e) {
      return InvalidInput(path + ": pixel_size_um: " + e.what());
    }
    if (!(std::isfinite(*pixel_size_um) && *pixel_size_um > 0))
      return InvalidInput(path + ": pixel_size_um must be finite and > 0");
  }
  std::vector<RecordedFrame> rows;
  for (size_t i = 0; i < root["frames"].size(); ++i) {
    Result<RecordedFrame> f = ReadYamlFrame(root["frames"][i], path + ": frames[" + std::to_string(i) + "]");
    if (!f.ok()) return f.status();
    rows.push_back(*f);
  }
  return rows;
}

std::string FindSidecar(const RecordingOptions& o) {
  if (!o.sidecar.empty()) return o.sidecar;
  for (const char* name : {"frames.csv", "frames.yaml", "frames.yml"})
    if (fs::exists(fs::path(o.dir) / name)) return (fs::path(o.dir) / name).string();
  return "";
}

// Rows of the sidecar, or every image of the directory in name order.
Result<std::vector<RecordedFrame>> ListFrames(const RecordingOptions& o, double* pixel_size_um) {
  const std::string sidecar = FindSidecar(o);
  if (sidecar.empty()) {
    std::vector<RecordedFrame> rows;
    for (const auto& e : fs::directory_iterator(o.dir))
      if (e.is_regular_file() && IsImageFile(e.path())) {
        RecordedFrame f;
        f.file = e.path().filename().string();
        rows.push_back(std::move(f));
      }
    std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.file < b.file; });
    return rows;
  }
  if (!fs::exists(sidecar)) return InvalidInput("sidecar " + sidecar + " does not exist");
  const std::string ext = fs::path(sidecar).extension().string();
  if (ext == ".csv") return ReadCsv(sidecar);
  if (ext == ".yaml" || ext == ".yml") return ReadYaml(sidecar, pixel_size_um);
  return InvalidInput("sidecar " + sidecar + ": not .csv, .yaml or .yml");
}

Status DecodeAll(const RecordingOptions& o, std::vector<RecordedFrame>* frames) {
  for (RecordedFrame& f : *frames) {
    const fs::path p = fs::path(f.file).is_absolute() ? fs::path(f.file) : fs::path(o.dir) / f.file;
    if (!fs::exists(p)) return InvalidInput("recording " + o.dir + ": image " + p.string() + " does not exist");
    Result<cv::Mat> m = Decode(p.string());
    if (!m.ok()) return m.status();
    f.file = p.string();
    f.image = *m;
    const cv::Mat& first = frames->front().image;
    if (f.image.size() != first.size() || f.image.depth() != first.depth())
      return InvalidInput("recording " + o.dir + ": " + p.string() + " is " + std::to_string(f.image.cols) + "x" +
                          std::to_string(f.image.rows) + (f.image.depth() == CV_8U ? " 8-bit" : " 16-bit") +
                          ", the first frame " + std::to_string(first.cols) + "x" + std::to_string(first.rows) +
                          (first.depth() == CV_8U ? " 8-bit" : " 16-bit") + " (one size and depth per recording)");
  }
  return Status::Ok();
}

double PoseDistance(const Pose6& a, const Pose6& b, double w) {
  const double t = std::hypot(a.x_um - b.x_um, a.y_um - b.y_um, a.z_um - b.z_um);
  const double r = std::hypot(a.rx_rad - b.rx_rad, a.ry_rad - b.ry_rad, a.rz_rad - b.rz_rad);
  return t + w * r;
}

}  // namespace

const OptionTable<RecordingOptions>& RecordingOptionTable() {
  using O = RecordingOptions;
  static const auto table =
      OptionTable<O>("imaging config: files")
          .Add("dir", &O::dir, "a directory", [](const std::string& d) {
                 return d.empty() ? std::string("dir: the recording's directory is required") : std::string();
               },
               "the recording (required with backend files)")
          .Add("sidecar", &O::sidecar, "a file name", {}, "path of the sidecar; \"\": `DIR/frames.csv` / `frames.yaml` if present")
          .Add("order", &O::order, OneOf{{"sequence", "nearest_pose", "nearest_wd"}}, "which frame is served next")
          .Add("loop", &O::loop, "sequence: start again after the last frame")
          .Add("pixel_size_um", &O::pixel_size_um, Above(0), "of the recording (the YAML sidecar may set it)")
          .Add("magnification", &O::magnification, Above(0), "when the sidecar has none")
          .Add("working_distance_mm", &O::working_distance_mm, Above(0), "when the sidecar has none")
          .Add("rotation_weight_um_per_rad", &O::rotation_weight_um_per_rad, AtLeast(0),
               "nearest_pose: distance = |dt|_um + weight * |dr|_rad")
          .Add("max_frames", &O::max_frames, InRange(1, 1e7), "all are decoded at load (refused early)");
  return table;
}

bool RecordingOptions::IsValid(std::string* why) const {
  std::string w;
  if (RecordingOptionTable().Validate(*this, &w)) return true;
  if (why) *why = "files." + w;
  return false;
}

RecordingOrder RecordingOptions::Order() const {
  if (order == "nearest_pose") return RecordingOrder::kNearestPose;
  if (order == "nearest_wd") return RecordingOrder::kNearestWd;
  return RecordingOrder::kSequence;
}

RecordingOptions ReadRecordingOptions(const YAML::Node& node) {
  return RecordingOptionTable().Read(node);  // checked by IsValid at load (the CLI may still set dir)
}

Result<Recording> Recording::Load(const RecordingOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput(why);
  if (!fs::is_directory(options.dir)) return InvalidInput("recording " + options.dir + " is not a directory");
  Recording r;
  r.options_ = options;
  Result<std::vector<RecordedFrame>> rows = ListFrames(options, &r.options_.pixel_size_um);
  if (!rows.ok()) return rows.status();
  r.frames_ = *rows;
  if (r.frames_.empty()) return InvalidInput("recording " + options.dir + " has no images");
  if (r.frames_.size() > options.max_frames)
    return InvalidInput("recording " + options.dir + " has " + std::to_string(r.frames_.size()) +
                        " frames, more than files.max_frames = " + std::to_string(options.max_frames));
  if (Status s = DecodeAll(r.options_, &r.frames_); !s.ok()) return s;
  for (const RecordedFrame& f : r.frames_) {
    if (options.Order() == RecordingOrder::kNearestPose && !f.pose)
      return InvalidInput("files.order nearest_pose: " + f.file + " has no recorded pose in the sidecar");
    if (options.Order() == RecordingOrder::kNearestWd && !f.wd_mm)
      return InvalidInput("files.order nearest_wd: " + f.file + " has no wd_mm in the sidecar");
  }
  return r;
}

Result<size_t> Recording::Pick(const Pose6& pose, double wd_mm) {
  switch (options_.Order()) {
    case RecordingOrder::kSequence: {
      if (next_ >= frames_.size()) {
        if (!options_.loop)
          return Failed("recording " + options_.dir + " exhausted after " + std::to_string(frames_.size()) +
                        " frames (files.loop is false)");
        next_ = 0;
      }
      return next_++;
    }
    case RecordingOrder::kNearestPose: {
      size_t best = 0;
      for (size_t i = 1; i < frames_.size(); ++i)
        if (PoseDistance(*frames_[i].pose, pose, options_.rotation_weight_um_per_rad) <
            PoseDistance(*frames_[best].pose, pose, options_.rotation_weight_um_per_rad))
          best = i;
      return best;
    }
    case RecordingOrder::kNearestWd: {
      size_t best = 0;
      for (size_t i = 1; i < frames_.size(); ++i)
        if (std::abs(*frames_[i].wd_mm - wd_mm) < std::abs(*frames_[best].wd_mm - wd_mm)) best = i;
      return best;
    }
  }
  return Failed("unknown order");
}

Frame Recording::ToFrame(size_t index) const {
  const RecordedFrame& r = frames_.at(index);
  Frame f;
  f.image = r.image;
  f.pixel_size_um = options_.pixel_size_um;
  f.magnification = r.magnification.value_or(options_.magnification);
  f.working_distance_mm = r.wd_mm.value_or(options_.working_distance_mm);
  f.stage_pose = r.pose;
  return f;
}

}  // namespace semvs::imaging
