// DBoW2's training on a descriptor file written by `benches/train_scale.rs`, for the side by
// side figure of issue 18 item 4. Built by `scripts/build-dbow2` against upstream
// dorian3d/DBoW2 (not vendored here) and OpenCV.
//
// Usage: train_dbow2 FILE [k L]   (default k = 10, L = 6)
// FILE: u32 image count, then per image a u32 descriptor count and count × 32 bytes (all
// little-endian). Runs TemplatedVocabulary<FORB::TDescriptor, FORB>::create(features, k, L,
// TF_IDF, L1_NORM) once and prints one line: descriptors, images, words, wall and process CPU
// seconds of create(), and the process's peak resident memory (VmHWM) after it.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "DBoW2/FORB.h"
#include "DBoW2/TemplatedVocabulary.h"

static double process_cpu_s() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static std::string status_field(const char *name) {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(name, 0) == 0) return line.substr(line.find_first_not_of(" \t", std::string(name).size()));
  return "?";
}

static uint32_t read_u32(std::ifstream &f) {
  unsigned char b[4];
  if (!f.read(reinterpret_cast<char *>(b), 4)) {
    std::cerr << "truncated file\n";
    std::exit(2);
  }
  return b[0] | (b[1] << 8) | (b[2] << 16) | (uint32_t(b[3]) << 24);
}

int main(int argc, char **argv) {
  if (argc != 2 && argc != 4) {
    std::cerr << "usage: " << argv[0] << " FILE [k L]\n";
    return 2;
  }
  const int k = argc == 4 ? std::atoi(argv[2]) : 10;
  const int L = argc == 4 ? std::atoi(argv[3]) : 6;
  std::ifstream f(argv[1], std::ios::binary);
  if (!f) {
    std::cerr << "cannot open " << argv[1] << "\n";
    return 2;
  }
  const uint32_t images = read_u32(f);
  std::vector<std::vector<cv::Mat>> features(images);
  size_t total = 0;
  for (auto &image : features) {
    const uint32_t n = read_u32(f);
    image.reserve(n);
    for (uint32_t i = 0; i < n; ++i) {
      cv::Mat d(1, 32, CV_8U);
      if (!f.read(reinterpret_cast<char *>(d.data), 32)) {
        std::cerr << "truncated file\n";
        return 2;
      }
      image.push_back(d);
    }
    total += n;
  }
  DBoW2::TemplatedVocabulary<DBoW2::FORB::TDescriptor, DBoW2::FORB> voc(k, L, DBoW2::TF_IDF,
                                                                       DBoW2::L1_NORM);
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = process_cpu_s();
  voc.create(features);
  const double cpu = process_cpu_s() - c0;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("dbow2 k%dL%d: %zu descriptors, %u images, %u words, create %.2f s wall, %.2f s process CPU, VmHWM %s\n",
              k, L, total, images, voc.size(), wall, cpu, status_field("VmHWM:").c_str());
  return 0;
}
