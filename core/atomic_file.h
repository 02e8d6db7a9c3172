#pragma once
// Every output is written atomically: to a temporary file beside the target,
// flushed, then renamed over it, so a reader never sees a half-written file.
#include <functional>
#include <string>
#include <vector>

namespace stepover {

// Writes `bytes` to `path` atomically (temporary file, fsync, rename). On any failure
// (read-only folder, full disk, ...) the temporary is removed, `path` is left as it was
// and std::runtime_error says "cannot write PATH: REASON" on one line.
void WriteFileAtomic(const std::string& path, const std::string& bytes);
void WriteFileAtomic(const std::string& path, const std::vector<unsigned char>& bytes);

// Calls `write(tmp_path)` to produce the file at a temporary path, then renames it
// onto `path`. For libraries that insist on writing by file name (OpenEXR, FileStorage).
// The temporary keeps the target's extension so that format detection still works.
void WriteFileAtomicVia(const std::string& path, const std::function<void(const std::string& tmp)>& write);

// Reads a whole file; throws InputError(path, "", "a readable file") when it cannot.
std::string ReadFile(const std::string& path);

// Creates a directory and its parents (no error if it exists).
void MakeDirs(const std::string& dir);

// Creates `dir` and checks that a file can be created in it (std::runtime_error "cannot
// write to DIR: REASON" otherwise): commands call it before long work whose outputs go
// there, so that a read-only folder fails at once, not at the end.
void CheckWritableDir(const std::string& dir);

}  // namespace stepover
