// files.hpp: the output lock and the exclusive creation rules, in one process and across a fork.
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "slipsweep/files.hpp"
#include "slipsweep/model.hpp"
#include "slipsweep/output.hpp"
#include "support/message_of.hpp"
#include "support/temp_dir.hpp"

using namespace slipsweep;
using slipsweep::test::message_of;
using slipsweep::test::TempDir;
namespace fs = std::filesystem;

namespace {
std::string slurp(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void spit(const std::string& path, const std::string& text) { std::ofstream(path) << text; }
}  // namespace

TEST_CASE("files: the output lock excludes a second holder and names the first", "[files]") {
  TempDir tmp;
  const std::string out = tmp.file("o.h5");
  {
    OutputLock first = OutputLock::acquire(out);
    REQUIRE(first.held());
    CHECK(slurp(out + ".lock") == "slipsweep pid " + std::to_string(::getpid()) + "\n");
    const std::string msg = message_of<InputError>([&] { OutputLock::acquire(out); });
    CHECK(msg == "another slipsweep is writing " + out + " (pid " + std::to_string(::getpid()) + "); " + out +
                     ".lock is its lock");
    // Another process is refused too, and changes nothing.
    const pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
      int code = 3;
      try {
        OutputLock::acquire(out);
        code = 0;
      } catch (const InputError&) {
        code = 2;
      } catch (...) {
      }
      ::_exit(code);
    }
    int status = 0;
    REQUIRE(::waitpid(pid, &status, 0) == pid);
    CHECK(WEXITSTATUS(status) == 2);
    CHECK(slurp(out + ".lock") == "slipsweep pid " + std::to_string(::getpid()) + "\n");
  }
  CHECK_FALSE(fs::exists(out + ".lock"));  // removed by its holder
  OutputLock again = OutputLock::acquire(out);
  CHECK(again.held());
}

TEST_CASE("files: a stale lock file is taken over; a link or a foreign file at its name is refused", "[files]") {
  TempDir tmp;
  const std::string out = tmp.file("o.h5");
  // A killed command's lock file (nobody holds the lock): empty, or with a pid.
  for (const char* stale : {"", "slipsweep pid 12345\n"}) {
    spit(out + ".lock", stale);
    OutputLock lock = OutputLock::acquire(out);
    CHECK(slurp(out + ".lock") == "slipsweep pid " + std::to_string(::getpid()) + "\n");
  }
  // Anything else stays as it is.
  const std::string precious = tmp.file("precious.txt");
  spit(precious, "precious");
  fs::create_symlink(precious, out + ".lock");
  CHECK(message_of<InputError>([&] { OutputLock::acquire(out); }).find("symbolic link") != std::string::npos);
  fs::remove(out + ".lock");
  fs::create_hard_link(precious, out + ".lock");
  CHECK(message_of<InputError>([&] { OutputLock::acquire(out); }).find("not a slipsweep lock file") !=
        std::string::npos);
  fs::remove(out + ".lock");
  spit(out + ".lock", "my notes");
  CHECK(message_of<InputError>([&] { OutputLock::acquire(out); }).find("not a slipsweep lock file") !=
        std::string::npos);
  CHECK(slurp(out + ".lock") == "my notes");
  CHECK(slurp(precious) == "precious");
}

TEST_CASE("files: create_new never opens through a link; remove_stale removes the entry only", "[files]") {
  TempDir tmp;
  const std::string precious = tmp.file("precious.txt");
  spit(precious, "precious");
  const std::string name = tmp.file("x.partial");
  fs::create_symlink(precious, name);
  CHECK(message_of<RuntimeError>([&] { create_new(name); }).rfind(name + ": cannot create the file: ", 0) == 0);
  fs::remove(name);
  fs::create_symlink(tmp.file("nowhere"), name);  // dangling: O_EXCL refuses it as well
  CHECK_THROWS_AS(create_new(name), RuntimeError);
  CHECK_FALSE(fs::exists(tmp.file("nowhere")));
  remove_stale(name);
  CHECK_FALSE(entry_exists(name));
  fs::create_symlink(precious, name);
  CHECK_THROWS_AS(require_regular_or_absent(name, "a test"), InputError);
  remove_stale(name);
  CHECK(slurp(precious) == "precious");
  const int fd = create_new(name);
  CHECK(fd >= 0);
  ::close(fd);
  CHECK(fs::is_regular_file(fs::symlink_status(name)));
  fs::create_directory(tmp.file("d"));
  CHECK_THROWS_AS(remove_stale(tmp.file("d")), InputError);
}

TEST_CASE("files: an output that is an input is caught by device and inode", "[files]") {
  TempDir tmp;
  const std::string in = tmp.file("s.json");
  spit(in, "{}");
  fs::create_directory(tmp.file("sub"));
  fs::create_hard_link(in, tmp.file("alias.json"));
  for (const std::string& out : {in, tmp.file("sub/../s.json"), tmp.file("./s.json"), tmp.file("alias.json")})
    CHECK(message_of<InputError>([&] { refuse_output_is_input(out, {tmp.file("other"), in}); })
              .find("is the input file") != std::string::npos);
  CHECK_NOTHROW(refuse_output_is_input(tmp.file("new.h5"), {in}));
  spit(tmp.file("other.h5"), "x");
  CHECK_NOTHROW(refuse_output_is_input(tmp.file("other.h5"), {in}));
  // The names made beside the output: "x.h5.partial" (or .tmp, .lock) linked to the input.
  for (const std::string suffix : {".partial", ".tmp", ".lock"}) {
    const std::string out = tmp.file("x" + suffix + ".h5");
    fs::create_hard_link(in, out + suffix);
    CHECK(message_of<InputError>([&] { refuse_output_is_input(out, {in}); }) ==
          "-o " + out + " (its " + suffix + " file " + out + suffix + "): is the input file " + in +
              "; choose another output");
    fs::remove(out + suffix);
    CHECK_NOTHROW(refuse_output_is_input(out, {in}));
  }
}
