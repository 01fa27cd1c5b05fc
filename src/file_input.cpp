#include "file_input.hpp"

#include "ctrkit/input_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace ctrkit::detail {
namespace {

struct Fd {
  int fd;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

std::string file_type(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

}  // namespace

std::string byte_size_text(std::size_t bytes) {
  if (bytes >= (std::size_t{1} << 30) && bytes % (std::size_t{1} << 30) == 0)
    return std::to_string(bytes >> 30) + " GiB";
  if (bytes >= (std::size_t{1} << 20) && bytes % (std::size_t{1} << 20) == 0)
    return std::to_string(bytes >> 20) + " MiB";
  return std::to_string(bytes) + " bytes";
}

std::string read_regular_file(const std::string& path, std::size_t max_bytes, const char* kind) {
  // O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer.
  Fd f{::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY)};
  if (f.fd < 0) throw FileInputError(std::string("cannot read: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(f.fd, &st) != 0) throw FileInputError(std::string("cannot read: ") + std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    throw FileInputError("cannot read: " + file_type(st.st_mode) + ", not a regular file");
  const auto size = static_cast<unsigned long long>(st.st_size);
  auto too_big = [&](unsigned long long n) {
    return FileInputError("is " + std::to_string(n) + " bytes; a " + kind + " is at most " +
                          byte_size_text(max_bytes));
  };
  if (size > max_bytes) throw too_big(size);
  // Read until end of file, but never past the cap: the file may grow while we read.
  std::string bytes(static_cast<std::size_t>(size) + 1, '\0');
  std::size_t got = 0;
  for (;;) {
    if (got == bytes.size()) {
      if (bytes.size() > max_bytes) throw too_big(got);
      bytes.resize(std::min(max_bytes + 1, bytes.size() * 2));
    }
    const ssize_t n = ::read(f.fd, &bytes[got], bytes.size() - got);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw FileInputError(std::string("read error: ") + std::strerror(errno));
    }
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
  }
  if (got > max_bytes) throw too_big(got);
  bytes.resize(got);
  return bytes;
}

}  // namespace ctrkit::detail

namespace ctrkit {

std::string read_input_file(const std::string& path, std::size_t max_bytes, const std::string& kind) {
  try {
    return detail::read_regular_file(path, max_bytes, kind.c_str());
  } catch (const detail::FileInputError& e) {
    throw InputError(path + ": " + e.what());
  }
}

}  // namespace ctrkit
