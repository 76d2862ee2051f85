// A one-line progress bar on stderr for the batch commands (experiments): drawn only when stderr
// is a terminal, redrawn at most once per permille, with the elapsed time and an optional note.
#pragma once

#include <chrono>
#include <cstdio>
#include <string>
#include <unistd.h>

namespace fmpc::app {

class ProgressBar {
 public:
  ProgressBar() : tty_(isatty(fileno(stderr)) != 0), start_(std::chrono::steady_clock::now()) {}
  //! done of total runs; note (e.g. "3 failed") is printed after the counts.
  void show(int done, int total, const std::string& note = "") {
    if (!tty_ || total <= 0) return;
    const int permille = static_cast<int>(1000LL * done / total);
    if (permille == last_ && done != total && note == last_note_) return;
    last_ = permille;
    last_note_ = note;
    const int width = 40, filled = width * done / total;
    std::fprintf(stderr, "\r[%s%s] %d/%d runs, %.0f s%s%s", std::string(static_cast<size_t>(filled), '#').c_str(),
                 std::string(static_cast<size_t>(width - filled), '.').c_str(), done, total, elapsed(),
                 note.empty() ? "" : ", ", note.c_str());
    if (done == total) std::fputc('\n', stderr);
    std::fflush(stderr);
  }
  double elapsed() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }

 private:
  bool tty_;
  std::chrono::steady_clock::time_point start_;
  int last_ = -1;
  std::string last_note_;
};

}  // namespace fmpc::app
