#include "file_input.hpp"

#include "ctrkit/input_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <string>
#include "error_message.hpp"

using namespace ctrkit::detail;

namespace {

std::string error_of(const std::string& path, std::size_t max = 100) {
  return ctrkit::testing::message_of<FileInputError>([&] { read_regular_file(path, max, "test file"); });
}

}  // namespace

TEST(FileInput, ReadsRegularFilesUpToTheCap) {
  const std::string path = ::testing::TempDir() + "ctrkit_file_input_" + std::to_string(::getpid());
  std::ofstream(path, std::ios::binary) << std::string(100, 'x');
  EXPECT_EQ(read_regular_file(path, 100, "test file"), std::string(100, 'x'));
  EXPECT_EQ(error_of(path, 99), "is 100 bytes; a test file is at most 99 bytes");
  ::unlink(path.c_str());
  EXPECT_EQ(error_of(path), "cannot read: No such file or directory");
}

TEST(FileInput, RefusesWhatIsNotARegularFile) {
  EXPECT_EQ(error_of("/dev/zero"), "cannot read: a character device, not a regular file");
  EXPECT_EQ(error_of("/dev/null"), "cannot read: a character device, not a regular file");
  EXPECT_EQ(error_of("/"), "cannot read: a directory, not a regular file");
  const std::string fifo = ::testing::TempDir() + "ctrkit_file_input_fifo_" + std::to_string(::getpid());
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string message = error_of(fifo);  // returns at once: the open does not wait for a writer
  ::unlink(fifo.c_str());
  EXPECT_EQ(message, "cannot read: a FIFO, not a regular file");
}

TEST(FileInput, SizeText) {
  EXPECT_EQ(byte_size_text(std::size_t{1} << 20), "1 MiB");
  EXPECT_EQ(byte_size_text(std::size_t{2} << 30), "2 GiB");
  EXPECT_EQ(byte_size_text(1000), "1000 bytes");
}

// The public reader (CSV files of the Python package use it): the same checks, as the
// core's InputError naming the file.
TEST(FileInput, PublicReaderNamesTheFile) {
  try {
    ctrkit::read_input_file("/dev/zero", 100, "trajectory file");
    FAIL() << "read /dev/zero";
  } catch (const ctrkit::InputError& e) {
    EXPECT_EQ(std::string(e.what()), "/dev/zero: cannot read: a character device, not a regular file");
  }
}
