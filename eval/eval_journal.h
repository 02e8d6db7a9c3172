#pragma once
// Resumable `stepover eval` (issue 14): the runs of every finished batch are appended to
// OUT/.eval_journal.jsonl (one JSON line each, as runs.json holds a run, then fsync),
// and the contact sheet's samples go to OUT/.eval_journal_samples/. An eval killed at
// any point and started again with the same --out reads them back and measures only the
// runs that are missing; the outputs are those of an uninterrupted run (timings aside).
// WriteEvalOutputs removes the journal once runs.csv, runs.json, summary.json, report.md
// and the plots are written.
//
// The journal's first line is a key: a fingerprint of the sweep's scenes, the methods,
// the metrics options and the program's revision. A journal with another key (another
// sweep or build wrote it) is discarded with a note on stderr. A torn last line (a kill
// during the write) is dropped. While an eval holds the journal (an exclusive flock),
// a second eval on the same --out fails at once (exit 2).
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "eval/evaluate.h"
#include "eval/metrics.h"

namespace stepover::eval {

class EvalJournal {
 public:
  // Opens or creates the journal in `out_dir` (created) for `key`.
  EvalJournal(const std::string& out_dir, const std::string& key);
  ~EvalJournal();
  EvalJournal(const EvalJournal&) = delete;
  EvalJournal& operator=(const EvalJournal&) = delete;

  // The run of scene `index` by `method` journaled by an earlier, interrupted eval.
  const RunRecord* Find(int index, const std::string& method) const;
  int NumRuns() const { return static_cast<int>(runs_.size()); }

  // Appends `runs` (one write, then fsync); std::runtime_error "cannot write ..." on failure.
  void Append(const std::vector<RunRecord>& runs);

  // A contact-sheet sample of scene `index` (its masks by method name).
  void SaveSample(int index, const ContactSample& sample);
  std::optional<ContactSample> LoadSample(int index, const std::vector<std::string>& methods) const;

  static std::string JournalPath(const std::string& out_dir);
  static std::string SamplesDir(const std::string& out_dir);
  // Removes the journal and the samples of `out_dir` (nothing when there are none).
  static void Remove(const std::string& out_dir);

 private:
  std::string out_dir_, path_;
  int fd_ = -1;
  std::map<std::pair<int, std::string>, RunRecord> runs_;
};

// The journal key of an evaluation: SHA-256 over the scenes (index, name, every key the
// sweep sets), the flattened base scene, the methods, the metrics options and the git
// revision of the program.
std::string EvalJournalKey(const std::vector<SweepItem>& items, const nlohmann::json& base_keys,
                           const std::vector<Method>& methods, const EvalOptions& options);

}  // namespace stepover::eval
