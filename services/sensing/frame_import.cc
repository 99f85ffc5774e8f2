#include "services/sensing/frame_import.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "common/cloud_codec.h"
#include "common/image_codec.h"
#include "common/proto_geometry.h"

namespace rackscan::sensing {
namespace {

namespace fs = std::filesystem;

constexpr double kEarthRadiusM = 6378137.0;
constexpr int kKittiFieldsPerPoint = 4;
constexpr int64_t kNanosPerSecond = 1000000000;

// Files in `dir` with extension `ext`, keyed by the number in their stem (KITTI names them 0000000000...).
std::map<int, fs::path> NumberedFiles(const fs::path& dir, const std::string& ext) {
  std::map<int, fs::path> files;
  std::error_code error;
  if (!fs::is_directory(dir, error)) return files;
  for (const auto& entry : fs::directory_iterator(dir, error)) {
    if (entry.path().extension() != ext) continue;
    // Frame numbers: digits only ("0000000042"); "-5" or "+5" is no KITTI frame.
    const std::string stem = entry.path().stem().string();
    int index = 0;
    if (!stem.empty() && std::all_of(stem.begin(), stem.end(), [](char c) { return c >= '0' && c <= '9'; }) &&
        absl::SimpleAtoi(stem, &index)) {
      files[index] = entry.path();
    }
  }
  return files;
}

absl::StatusOr<std::string> ReadFile(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return absl::NotFoundError(absl::StrCat("cannot read '", path.string(), "'"));
  std::stringstream bytes;
  bytes << file.rdbuf();
  return bytes.str();
}

// "2011-09-26 13:02:25.964389445" -> ns since the epoch (UTC).
absl::StatusOr<int64_t> ParseKittiTimestamp(const std::string& text) {
  std::tm tm{};
  const char* rest = strptime(text.c_str(), "%Y-%m-%d %H:%M:%S", &tm);
  if (rest == nullptr) return absl::InvalidArgumentError(absl::StrCat("bad KITTI timestamp '", text, "'"));
  int64_t fraction_ns = 0;
  if (*rest == '.') {
    std::string digits(rest + 1);
    digits = digits.substr(0, 9);
    while (digits.size() < 9) digits.push_back('0');
    if (!absl::SimpleAtoi(digits, &fraction_ns)) {
      return absl::InvalidArgumentError(absl::StrCat("bad KITTI timestamp '", text, "'"));
    }
  }
  return static_cast<int64_t>(timegm(&tm)) * kNanosPerSecond + fraction_ns;
}

absl::StatusOr<PointCloud> ReadKittiBin(const fs::path& path) {
  absl::StatusOr<std::string> bytes = ReadFile(path);
  if (!bytes.ok()) return bytes.status();
  const size_t stride = kKittiFieldsPerPoint * sizeof(float);
  if (bytes->size() % stride != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("'", path.string(), "' is ", bytes->size(), " bytes, not a multiple of ", stride));
  }
  PointCloud cloud;
  cloud.frame = "velodyne";
  cloud.points.resize(bytes->size() / stride);
  std::memcpy(cloud.points.data(), bytes->data(), bytes->size());
  return cloud;
}

}  // namespace

absl::StatusOr<std::vector<v1::Frame>> ImportKittiRaw(const std::string& sequence_dir, const std::string& vehicle_id,
                                                      int max_frames) {
  const fs::path root(sequence_dir);
  const auto clouds = NumberedFiles(root / "velodyne_points" / "data", ".bin");
  const auto images = NumberedFiles(root / "image_02" / "data", ".png");
  const auto oxts = NumberedFiles(root / "oxts" / "data", ".txt");
  if (clouds.empty() && images.empty() && oxts.empty()) {
    return absl::InvalidArgumentError(absl::StrCat("'", sequence_dir,
                                                   "' has no velodyne_points/data, image_02/data or oxts/data files"));
  }
  std::vector<int64_t> stamps;
  std::string stamps_from;
  for (const char* stamp_file : {"velodyne_points/timestamps.txt", "image_02/timestamps.txt", "oxts/timestamps.txt"}) {
    std::ifstream file(root / stamp_file);
    std::string line;
    int line_number = 0;
    while (file && std::getline(file, line)) {
      ++line_number;
      // Line k is frame k's stamp: a blank line would give every later frame its neighbour's.
      if (line.empty()) {
        return absl::InvalidArgumentError(absl::StrCat((root / stamp_file).string(), ":", line_number,
                                                       ": blank line; line k must hold frame k's timestamp"));
      }
      absl::StatusOr<int64_t> stamp = ParseKittiTimestamp(line);
      if (!stamp.ok()) return stamp.status();
      stamps.push_back(*stamp);
    }
    if (!stamps.empty()) {
      stamps_from = (root / stamp_file).string();
      break;
    }
  }
  std::set<int> indices;
  for (const auto* files : {&clouds, &images, &oxts}) {
    for (const auto& [index, path] : *files) indices.insert(index);
  }
  // Real stamps and the 10 Hz made-up ones must not mix: frames past the file's end would get 1970 stamps.
  if (!stamps.empty() && !indices.empty() && *indices.rbegin() >= static_cast<int>(stamps.size())) {
    return absl::InvalidArgumentError(absl::StrCat(stamps_from, " has ", stamps.size(), " timestamps, but there are ",
                                                   "data files up to frame ", *indices.rbegin()));
  }
  std::vector<v1::Frame> frames;
  double mercator_scale = 0.0;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  bool have_origin = false;
  for (int index : indices) {
    if (max_frames > 0 && static_cast<int>(frames.size()) >= max_frames) break;
    v1::Frame frame;
    frame.set_vehicle_id(vehicle_id);
    frame.set_sequence(frames.size());
    // Without timestamps the KITTI raw rate of 10 Hz is assumed.
    frame.set_stamp_ns(index < static_cast<int>(stamps.size()) ? stamps[index]
                                                               : (index + 1) * (kNanosPerSecond / 10));
    if (const auto it = clouds.find(index); it != clouds.end()) {
      absl::StatusOr<PointCloud> cloud = ReadKittiBin(it->second);
      if (!cloud.ok()) return cloud.status();
      absl::StatusOr<v1::PointCloud> encoded = EncodeCloud(*cloud);
      if (!encoded.ok()) return encoded.status();
      *frame.mutable_cloud() = std::move(*encoded);
    }
    if (const auto it = images.find(index); it != images.end()) {
      absl::StatusOr<std::string> png = ReadFile(it->second);
      if (!png.ok()) return png.status();
      const cv::Mat decoded = cv::imdecode(cv::Mat(1, static_cast<int>(png->size()), CV_8UC1, png->data()),
                                           cv::IMREAD_COLOR);
      if (decoded.empty()) return absl::InvalidArgumentError(absl::StrCat("'", it->second.string(), "' is not a PNG"));
      v1::Image* image = frame.mutable_image();
      image->set_frame("camera_02");
      image->set_encoding(v1::IMAGE_ENCODING_PNG);
      image->set_width(decoded.cols);
      image->set_height(decoded.rows);
      image->set_data(std::move(*png));
    }
    if (const auto it = oxts.find(index); it != oxts.end()) {
      absl::StatusOr<std::string> text = ReadFile(it->second);
      if (!text.ok()) return text.status();
      std::vector<double> values;
      for (absl::string_view token : absl::StrSplit(*text, absl::ByAnyChar(" \t\n"), absl::SkipEmpty())) {
        double value = 0;
        if (!absl::SimpleAtod(token, &value)) {
          return absl::InvalidArgumentError(absl::StrCat("'", it->second.string(), "' has a non-number '", token, "'"));
        }
        values.push_back(value);
      }
      if (values.size() < 6) {
        return absl::InvalidArgumentError(absl::StrCat("'", it->second.string(), "' needs lat lon alt roll pitch yaw"));
      }
      const double lat = values[0], lon = values[1], alt = values[2];
      if (!have_origin) mercator_scale = std::cos(lat * M_PI / 180.0);
      const Eigen::Vector3d position(mercator_scale * kEarthRadiusM * lon * M_PI / 180.0,
                                     mercator_scale * kEarthRadiusM * std::log(std::tan((90.0 + lat) * M_PI / 360.0)),
                                     alt);
      if (!have_origin) {
        origin = position;
        have_origin = true;
      }
      Rigid3 map_from_vehicle = Rigid3::Identity();
      map_from_vehicle.translation() = position - origin;
      map_from_vehicle.linear() = (Eigen::AngleAxisd(values[5], Eigen::Vector3d::UnitZ()) *
                                   Eigen::AngleAxisd(values[4], Eigen::Vector3d::UnitY()) *
                                   Eigen::AngleAxisd(values[3], Eigen::Vector3d::UnitX()))
                                      .toRotationMatrix();
      frame.mutable_pose()->set_stamp_ns(frame.stamp_ns());
      *frame.mutable_pose()->mutable_pose() = ToProto(map_from_vehicle, "map", "base_link");
    }
    frames.push_back(std::move(frame));
  }
  return frames;
}

absl::StatusOr<PointCloud> ReadPcd(const std::string& path) {
  absl::StatusOr<std::string> bytes = ReadFile(path);
  if (!bytes.ok()) return bytes.status();
  std::vector<std::string> fields;
  std::vector<int> sizes;
  std::vector<char> types;
  std::vector<int> counts;
  int64_t points = -1;
  std::string data_kind;
  size_t offset = 0;
  while (offset < bytes->size() && data_kind.empty()) {
    const size_t end = bytes->find('\n', offset);
    if (end == std::string::npos) break;
    const std::string line(absl::StripAsciiWhitespace(absl::string_view(*bytes).substr(offset, end - offset)));
    offset = end + 1;
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> tokens = absl::StrSplit(line, ' ', absl::SkipEmpty());
    const std::string key = tokens[0];
    tokens.erase(tokens.begin());
    if (key == "FIELDS") fields = tokens;
    if (key == "SIZE" || key == "COUNT") {
      for (const std::string& token : tokens) {
        int value = 0;
        if (!absl::SimpleAtoi(token, &value) || value <= 0) {
          return absl::InvalidArgumentError(absl::StrCat(path, ": bad ", key, " entry '", token, "'"));
        }
        (key == "SIZE" ? sizes : counts).push_back(value);
      }
    }
    if (key == "TYPE") {
      for (const std::string& token : tokens) types.push_back(token.empty() ? '?' : token[0]);
    }
    if (key == "POINTS" && (tokens.empty() || !absl::SimpleAtoi(tokens[0], &points))) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": bad POINTS line"));
    }
    if (key == "DATA") data_kind = tokens.empty() ? "?" : tokens[0];
  }
  if (counts.empty()) counts.assign(fields.size(), 1);
  if (fields.empty() || sizes.size() != fields.size() || types.size() != fields.size() ||
      counts.size() != fields.size() || points < 0 || data_kind.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": PCD header needs FIELDS, SIZE, TYPE, POINTS and DATA"));
  }
  if (data_kind == "binary_compressed") {
    return absl::UnimplementedError(absl::StrCat(path, ": binary_compressed PCD is not supported; save as binary"));
  }
  if (data_kind != "ascii" && data_kind != "binary") {
    return absl::InvalidArgumentError(absl::StrCat(path, ": unknown DATA kind '", data_kind, "'"));
  }
  // Byte offset (binary) and value index (ascii) of each wanted field.
  std::map<std::string, std::pair<size_t, size_t>> where;
  size_t byte_offset = 0;
  size_t value_index = 0;
  for (size_t i = 0; i < fields.size(); ++i) {
    if (fields[i] == "x" || fields[i] == "y" || fields[i] == "z" || fields[i] == "intensity") {
      if (types[i] != 'F' || sizes[i] != 4) {
        return absl::InvalidArgumentError(absl::StrCat(path, ": field ", fields[i], " must be float32 (TYPE F SIZE 4)"));
      }
      where[fields[i]] = {byte_offset, value_index};
    }
    byte_offset += static_cast<size_t>(sizes[i]) * counts[i];
    value_index += counts[i];
  }
  if (!where.count("x") || !where.count("y") || !where.count("z")) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": PCD has no x, y, z fields"));
  }
  // The header's POINTS is believed only as far as the data can hold it: each point takes its record's bytes
  // (binary) or at least two characters per value (ascii). A header of 4e12 points once aborted the import.
  const size_t data_bytes = bytes->size() - offset;
  const size_t min_point_bytes = data_kind == "binary" ? byte_offset : 2 * value_index;
  if (points < 0 || min_point_bytes == 0 || static_cast<uint64_t>(points) > data_bytes / min_point_bytes) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": the header declares ", points, " points, but its ",
                                                   data_bytes, " bytes of ", data_kind, " data hold at most ",
                                                   min_point_bytes > 0 ? data_bytes / min_point_bytes : 0));
  }
  PointCloud cloud;
  cloud.frame = "lidar";
  cloud.points.resize(points);
  if (data_kind == "binary") {
    for (int64_t p = 0; p < points; ++p) {
      const char* record = bytes->data() + offset + p * byte_offset;
      float* out[4] = {&cloud.points[p].x, &cloud.points[p].y, &cloud.points[p].z, &cloud.points[p].intensity};
      const char* names[4] = {"x", "y", "z", "intensity"};
      for (int k = 0; k < 4; ++k) {
        if (const auto it = where.find(names[k]); it != where.end()) std::memcpy(out[k], record + it->second.first, 4);
      }
    }
  } else {
    std::istringstream text(bytes->substr(offset));
    for (int64_t p = 0; p < points; ++p) {
      std::string line;
      if (!std::getline(text, line)) {
        return absl::InvalidArgumentError(absl::StrCat(path, ": ascii data ends after ", p, " of ", points, " points"));
      }
      std::vector<std::string> values = absl::StrSplit(line, ' ', absl::SkipEmpty());
      if (values.size() < value_index) {
        return absl::InvalidArgumentError(absl::StrCat(path, ": point ", p, " has too few values"));
      }
      float* out[4] = {&cloud.points[p].x, &cloud.points[p].y, &cloud.points[p].z, &cloud.points[p].intensity};
      const char* names[4] = {"x", "y", "z", "intensity"};
      for (int k = 0; k < 4; ++k) {
        const auto it = where.find(names[k]);
        if (it == where.end()) continue;
        if (!absl::SimpleAtof(values[it->second.second], out[k])) {
          return absl::InvalidArgumentError(absl::StrCat(path, ": point ", p, " has a non-number"));
        }
      }
    }
  }
  return cloud;
}

absl::StatusOr<std::vector<v1::Frame>> ImportPcdFolder(const std::string& folder, const std::string& vehicle_id,
                                                       double rate_hz, int max_frames) {
  if (!(rate_hz > 0)) return absl::InvalidArgumentError("PCD import rate must be positive Hz");
  std::vector<fs::path> files;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(folder, error)) {
    if (entry.path().extension() == ".pcd") files.push_back(entry.path());
  }
  if (error) return absl::NotFoundError(absl::StrCat("cannot list '", folder, "'"));
  std::sort(files.begin(), files.end());
  std::vector<v1::Frame> frames;
  for (const fs::path& path : files) {
    if (max_frames > 0 && static_cast<int>(frames.size()) >= max_frames) break;
    absl::StatusOr<PointCloud> cloud = ReadPcd(path.string());
    if (!cloud.ok()) return cloud.status();
    absl::StatusOr<v1::PointCloud> encoded = EncodeCloud(*cloud);
    if (!encoded.ok()) return encoded.status();
    v1::Frame frame;
    frame.set_vehicle_id(vehicle_id);
    frame.set_sequence(frames.size());
    frame.set_stamp_ns(static_cast<int64_t>((frames.size() + 1) * kNanosPerSecond / rate_hz));
    *frame.mutable_cloud() = std::move(*encoded);
    frames.push_back(std::move(frame));
  }
  if (frames.empty()) return absl::InvalidArgumentError(absl::StrCat("'", folder, "' has no .pcd files"));
  return frames;
}

absl::StatusOr<std::vector<v1::Frame>> ImportImageSequence(const std::string& pose_csv, const std::string& vehicle_id,
                                                           int max_frames) {
  std::ifstream file(pose_csv);
  if (!file) return absl::NotFoundError(absl::StrCat("cannot read '", pose_csv, "'"));
  const fs::path base = fs::path(pose_csv).parent_path();
  std::string line;
  std::getline(file, line);
  if (absl::StripAsciiWhitespace(line) != "stamp_ns,image,x,y,z,qw,qx,qy,qz") {
    return absl::InvalidArgumentError(
        absl::StrCat(pose_csv, ": the header must be stamp_ns,image,x,y,z,qw,qx,qy,qz"));
  }
  std::vector<v1::Frame> frames;
  int line_number = 1;
  while (std::getline(file, line)) {
    ++line_number;
    if (absl::StripAsciiWhitespace(line).empty()) continue;
    if (max_frames > 0 && static_cast<int>(frames.size()) >= max_frames) break;
    std::vector<std::string> cells = absl::StrSplit(line, ',');
    if (cells.size() != 9) return absl::InvalidArgumentError(absl::StrCat(pose_csv, ":", line_number, ": needs 9 columns"));
    int64_t stamp_ns = 0;
    double values[7];
    bool ok = absl::SimpleAtoi(cells[0], &stamp_ns);
    for (int i = 0; i < 7 && ok; ++i) ok = absl::SimpleAtod(cells[2 + i], &values[i]);
    if (!ok) return absl::InvalidArgumentError(absl::StrCat(pose_csv, ":", line_number, ": a cell is not a number"));
    absl::StatusOr<std::string> bytes = ReadFile(base / cells[1]);
    if (!bytes.ok()) return bytes.status();
    const cv::Mat decoded = cv::imdecode(cv::Mat(1, static_cast<int>(bytes->size()), CV_8UC1, bytes->data()),
                                         cv::IMREAD_COLOR);
    if (decoded.empty()) return absl::InvalidArgumentError(absl::StrCat("'", cells[1], "' is not an image"));
    absl::StatusOr<v1::Image> image = EncodeImage(decoded, v1::IMAGE_ENCODING_PNG, "camera_front");
    if (!image.ok()) return image.status();
    v1::Frame frame;
    frame.set_vehicle_id(vehicle_id);
    frame.set_sequence(frames.size());
    frame.set_stamp_ns(stamp_ns);
    *frame.mutable_image() = std::move(*image);
    v1::Pose3 pose;
    pose.set_parent_frame("map");
    pose.set_child_frame("base_link");
    pose.mutable_translation()->set_x(values[0]);
    pose.mutable_translation()->set_y(values[1]);
    pose.mutable_translation()->set_z(values[2]);
    pose.mutable_rotation()->set_w(values[3]);
    pose.mutable_rotation()->set_x(values[4]);
    pose.mutable_rotation()->set_y(values[5]);
    pose.mutable_rotation()->set_z(values[6]);
    frame.mutable_pose()->set_stamp_ns(stamp_ns);
    *frame.mutable_pose()->mutable_pose() = pose;
    frames.push_back(std::move(frame));
  }
  return frames;
}

}  // namespace rackscan::sensing
