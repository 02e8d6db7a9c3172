#include "eval/eval_journal.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/error.h"
#include "core/image_io.h"
#include "eval/sha256.h"

namespace stepover::eval {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr const char* kFormat = "stepover eval journal 1";

[[noreturn]] void Failed(const std::string& path, int err) {
  throw std::runtime_error("cannot write " + path + ": " + std::strerror(err));
}

void WriteAll(int fd, const std::string& bytes, const std::string& path) {
  for (size_t done = 0; done < bytes.size();) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) Failed(path, errno);
    done += static_cast<size_t>(n);
  }
}

std::string SampleFile(const std::string& out_dir, int index, const std::string& part) {
  return (fs::path(EvalJournal::SamplesDir(out_dir)) / (std::to_string(index) + "_" + part)).string();
}

}  // namespace

std::string EvalJournal::JournalPath(const std::string& out_dir) {
  return (fs::path(out_dir) / ".eval_journal.jsonl").string();
}
std::string EvalJournal::SamplesDir(const std::string& out_dir) {
  return (fs::path(out_dir) / ".eval_journal_samples").string();
}

void EvalJournal::Remove(const std::string& out_dir) {
  std::error_code ec;
  fs::remove_all(SamplesDir(out_dir), ec);
  fs::remove(JournalPath(out_dir), ec);
}

EvalJournal::EvalJournal(const std::string& out_dir, const std::string& key)
    : out_dir_(out_dir), path_(JournalPath(out_dir)) {
  MakeDirs(out_dir);
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) Failed(path_, errno);
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    if (err == EWOULDBLOCK)
      throw InputError(out_dir, "--out", "a results folder no other stepover eval is writing (one is: " + path_ + ")");
    Failed(path_, err);
  }
  // The lines of an earlier eval: the key, then one run each. Reading stops at the first
  // line that is torn or malformed; the file is cut there.
  std::string text;
  try {
    text = ReadFile(path_);
  } catch (const std::exception&) {
  }
  size_t good = 0;  // bytes of whole, valid lines
  bool same_key = false;
  for (size_t pos = 0; pos < text.size();) {
    const size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) break;
    const json line = json::parse(text.begin() + static_cast<long>(pos), text.begin() + static_cast<long>(nl), nullptr, false);
    if (line.is_discarded()) break;
    if (pos == 0) {
      same_key = line.is_object() && line.value("format", "") == kFormat && line.value("key", "") == key;
      if (!same_key) break;
    } else {
      try {
        RunTable t = RunsFromJson(json{{"runs", json::array({line})}}, path_);
        RunRecord& r = t.runs.front();
        runs_[{r.index, r.method}] = std::move(r);
      } catch (const InputError&) {
        break;
      }
    }
    good = nl + 1;
    pos = nl + 1;
  }
  if (!same_key) {
    if (!text.empty())
      std::fprintf(stderr, "eval: %s is of another sweep, build or options: starting afresh\n", path_.c_str());
    runs_.clear();
    good = 0;
    std::error_code ec;
    fs::remove_all(SamplesDir(out_dir), ec);
  }
  if (::ftruncate(fd_, static_cast<off_t>(good)) != 0 || ::lseek(fd_, 0, SEEK_END) < 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    Failed(path_, err);
  }
  if (good == 0) {
    try {
      WriteAll(fd_, json{{"format", kFormat}, {"key", key}}.dump() + "\n", path_);
      if (::fsync(fd_) != 0) Failed(path_, errno);
    } catch (...) {
      if (::ftruncate(fd_, 0) != 0) {  // nothing more to do: the next run rewrites it
      }
      ::close(fd_);
      fd_ = -1;
      throw;
    }
  }
}

EvalJournal::~EvalJournal() {
  if (fd_ >= 0) ::close(fd_);
}

const RunRecord* EvalJournal::Find(int index, const std::string& method) const {
  const auto it = runs_.find({index, method});
  return it == runs_.end() ? nullptr : &it->second;
}

void EvalJournal::Append(const std::vector<RunRecord>& runs) {
  if (runs.empty()) return;
  RunTable t;
  for (const RunRecord& r : runs) t.runs.push_back(r);
  std::string lines;
  const json all = RunsJson(t);
  for (const json& o : all["runs"]) lines += o.dump() + "\n";
  // A failed write may leave a torn line: cut the file back to what it held.
  const off_t before = ::lseek(fd_, 0, SEEK_END);
  try {
    WriteAll(fd_, lines, path_);
    if (::fsync(fd_) != 0) Failed(path_, errno);
  } catch (...) {
    if (before >= 0 && ::ftruncate(fd_, before) == 0) ::lseek(fd_, 0, SEEK_END);
    throw;
  }
  // Not kept in runs_: Find serves the runs of the earlier eval, and a long sweep's runs
  // would grow the memory.
}

void EvalJournal::SaveSample(int index, const ContactSample& s) {
  MakeDirs(SamplesDir(out_dir_));
  WriteImageAtomic(SampleFile(out_dir_, index, "left.png"), s.left);
  WriteImageAtomic(SampleFile(out_dir_, index, "truth.png"), s.truth_mask);
  json methods = json::array();
  for (const auto& [name, mask] : s.method_masks) {
    methods.push_back(name);
    if (!mask.empty()) WriteImageAtomic(SampleFile(out_dir_, index, "mask_" + name + ".png"), mask);
  }
  // Last: its presence says the sample is complete.
  WriteFileAtomic(SampleFile(out_dir_, index, "sample.json"), json{{"label", s.label}, {"methods", methods}}.dump() + "\n");
}

std::optional<ContactSample> EvalJournal::LoadSample(int index, const std::vector<std::string>& methods) const {
  try {
    const std::string meta_path = SampleFile(out_dir_, index, "sample.json");
    if (!fs::exists(meta_path)) return std::nullopt;
    const json meta = json::parse(ReadFile(meta_path));
    ContactSample s;
    s.label = meta.at("label").get<std::string>();
    s.left = ReadImage(SampleFile(out_dir_, index, "left.png"));
    s.truth_mask = ReadImage(SampleFile(out_dir_, index, "truth.png"));
    for (const std::string& m : methods) {
      const std::string p = SampleFile(out_dir_, index, "mask_" + m + ".png");
      s.method_masks.emplace_back(m, fs::exists(p) ? ReadImage(p) : cv::Mat());
    }
    return s;
  } catch (const std::exception&) {
    return std::nullopt;  // damaged: the pair is measured again
  }
}

std::string EvalJournalKey(const std::vector<SweepItem>& items, const json& base_keys, const std::vector<Method>& methods,
                           const EvalOptions& options) {
  Sha256 h;
  auto add = [&h](const std::string& s) {
    h.Update(s);
    h.Update("\n", 1);
  };
  add(CurrentEnvironment(0).git_revision);
  add(base_keys.dump());
  for (const Method& m : methods) add("method " + m.name);
  add("sigma_d_px " + json(options.metrics.sigma_d_px).dump());
  for (const SweepItem& it : items) {
    json keys = json::array();
    for (const auto& [k, v] : it.keys) keys.push_back({k, v});
    add(std::to_string(it.index) + " " + it.name + " " + keys.dump());
  }
  return h.HexDigest();
}

}  // namespace stepover::eval
