#include "client/commands/report.h"

#include <fcntl.h>
#include <poll.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include "client/command.h"
#include "client/command_list.h"

#ifndef RISER_REPORT_SCRIPT_PATH
#define RISER_REPORT_SCRIPT_PATH "client/report/riser_report.py"
#endif

extern char** environ;

namespace riser::client {
namespace {

constexpr const char* kPython = "/usr/bin/python3";

std::string ScriptPath() {
  const char* env = std::getenv("RISER_REPORT_SCRIPT");
  if (env != nullptr && *env != '\0') return env;
  return RISER_REPORT_SCRIPT_PATH;
}

// Closes both ends of a pipe that are still open.
struct Pipe {
  std::array<int, 2> fd{-1, -1};
  ~Pipe() {
    for (int f : fd) {
      if (f >= 0) close(f);
    }
  }
  bool Open() { return pipe2(fd.data(), O_CLOEXEC) == 0; }
  void CloseWrite() {
    if (fd[1] >= 0) close(fd[1]);
    fd[1] = -1;
  }
};

// Checks the result file, the output folder, the script and python; kExitOk when all are there,
// else the exit code with the message written.
int CheckInputs(const std::string& result_path, const std::string& out_dir,
                const std::string& script, std::ostream& err) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (result_path.empty()) {
    err << "riser report: no result file given\n";
    return kExitBadInput;
  }
  if (!fs::exists(result_path, ec)) {
    err << "riser report: " << result_path << ": no such file\n";
    return kExitBadInput;
  }
  if (fs::is_directory(result_path, ec) || access(result_path.c_str(), R_OK) != 0) {
    err << "riser report: " << result_path << ": not a readable result file\n";
    return kExitBadInput;
  }
  if (out_dir.empty()) {
    err << "riser report: no output directory given (-o DIR)\n";
    return kExitBadInput;
  }
  if (access(script.c_str(), R_OK) != 0) {
    err << "riser report: the report script " << script
        << " is missing or unreadable; set RISER_REPORT_SCRIPT to its path\n";
    return kExitFailed;
  }
  if (access(kPython, X_OK) != 0) {
    err << "riser report: " << kPython
        << " not found; install python3 with python3-numpy, python3-h5py and "
           "python3-matplotlib\n";
    return kExitFailed;
  }
  return kExitOk;
}

// Starts `python3 SCRIPT RESULT -o DIR` with stdin from /dev/null and stdout and stderr into the
// write ends of the pipes, which it then closes here. Returns posix_spawn's error number.
int SpawnScript(const std::string& script, const std::string& result_path,
                const std::string& out_dir, Pipe& out_pipe, Pipe& err_pipe, pid_t& pid) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out_pipe.fd[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, err_pipe.fd[1], STDERR_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);

  std::vector<std::string> args = {kPython, script, result_path, "-o", out_dir};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  const int rc = posix_spawn(&pid, kPython, &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  out_pipe.CloseWrite();
  err_pipe.CloseWrite();
  return rc;
}

// Forwards the child's stdout to `out` and its stderr to `err` as they come, until both close.
void ForwardOutput(const Pipe& out_pipe, const Pipe& err_pipe, std::ostream& out,
                   std::ostream& err) {
  std::array<pollfd, 2> fds{pollfd{out_pipe.fd[0], POLLIN, 0}, pollfd{err_pipe.fd[0], POLLIN, 0}};
  std::array<std::ostream*, 2> sinks{&out, &err};
  int open_fds = 2;
  char buf[4096];
  while (open_fds > 0) {
    const int n = poll(fds.data(), fds.size(), -1);
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    for (std::size_t k = 0; k < fds.size(); ++k) {
      if (fds[k].fd < 0 || (fds[k].revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
      const ssize_t got = read(fds[k].fd, buf, sizeof buf);
      if (got > 0) {
        sinks[k]->write(buf, got);
        sinks[k]->flush();
      } else if (got == 0 || (errno != EINTR && errno != EAGAIN)) {
        fds[k].fd = -1;  // the Pipe destructor closes it
        --open_fds;
      }
    }
  }
}

// Waits for the script; its exit code mapped to the command's (the script exits 2 for bad input),
// with the page's path on `out` when it succeeded.
int ScriptOutcome(pid_t pid, const std::string& out_dir, std::ostream& out, std::ostream& err) {
  namespace fs = std::filesystem;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      err << "riser report: waitpid: " << std::strerror(errno) << "\n";
      return kExitFailed;
    }
  }
  if (WIFSIGNALED(status)) {
    err << "riser report: the report script was killed by signal " << WTERMSIG(status) << "\n";
    return kExitFailed;
  }
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code == kExitOk) {
    const fs::path page = fs::path(out_dir) / "index.html";
    out << "riser report: page " << page.string() << " (same content in "
        << (fs::path(out_dir) / "report.md").string() << ")\n";
    return kExitOk;
  }
  if (code == kExitBadInput) return kExitBadInput;
  err << "riser report: the report script failed (exit " << code << ")\n";
  return kExitFailed;
}

}  // namespace

int RunReport(const std::string& result_path, const std::string& out_dir, std::ostream& out,
              std::ostream& err) {
  const std::string script = ScriptPath();
  if (const int rc = CheckInputs(result_path, out_dir, script, err); rc != kExitOk) return rc;
  Pipe out_pipe, err_pipe;
  if (!out_pipe.Open() || !err_pipe.Open()) {
    err << "riser report: pipe: " << std::strerror(errno) << "\n";
    return kExitFailed;
  }
  pid_t pid = -1;
  if (const int rc = SpawnScript(script, result_path, out_dir, out_pipe, err_pipe, pid); rc != 0) {
    err << "riser report: cannot run " << kPython << ": " << std::strerror(rc) << "\n";
    return kExitFailed;
  }
  ForwardOutput(out_pipe, err_pipe, out, err);
  return ScriptOutcome(pid, out_dir, out, err);
}

namespace {

class ReportCommand : public Command {
 public:
  void Register(CLI::App& app) override {
    sub_ = app.add_subcommand(
        "report", "PNG figures like the seed paper's and a page with the cluster metrics of a run");
    sub_->add_option("RESULT", result_path_, "result file (HDF5) of a run")->required();
    sub_->add_option("-o,--out", report_dir_, "output folder for the figures and the page")
        ->required();
  }
  int Run(std::ostream& out, std::ostream& err) override {
    return RunReport(result_path_, report_dir_, out, err);
  }

 private:
  std::string result_path_;
  std::string report_dir_;
};

}  // namespace

std::unique_ptr<Command> NewReportCommand() { return std::make_unique<ReportCommand>(); }

}  // namespace riser::client
