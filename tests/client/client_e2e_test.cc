// Every potamoi-client subcommand against a real server process on loopback.
//
// The suite starts `potamoi-server` with a tiny random-weights model exported by
// tools/reference/export.py (or, where that binary is not built, `potamoi-server-fake`;
// POTAMOI_CLIENT_E2E_SERVER=real|fake forces one), on free ports, with a 6-sample dataset
// from `potamoi-synth generate`. Each client run is bounded by coreutils `timeout`. Skips
// when no server binary or no potamoi-synth is built; a failed export, dataset or server
// start fails the suite.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <future>
#include <sstream>
#include <thread>
#include <utility>

#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "opencv2/imgcodecs.hpp"
#include "tests/client/counting_ground_server.h"
#include "tests/client/misbehaving_stream_server.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

std::string Env(const char* name) {
  const char* v = std::getenv(name);
  return v == nullptr ? "" : v;
}

int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 ||
      getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    close(fd);
    return 0;
  }
  close(fd);
  return ntohs(addr.sin_port);
}

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// A child process (the server), stopped with SIGTERM then SIGKILL.
class Process {
 public:
  bool Start(const std::vector<std::string>& argv, const fs::path& log) {
    pid_ = fork();
    if (pid_ < 0) return false;
    if (pid_ == 0) {
      FILE* f = std::freopen(log.c_str(), "w", stdout);
      (void)f;
      dup2(STDOUT_FILENO, STDERR_FILENO);
      std::vector<char*> args;
      for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
    return true;
  }
  bool Running() {
    if (pid_ <= 0) return false;
    int status = 0;
    return waitpid(pid_, &status, WNOHANG) == 0;
  }
  void Stop() {
    if (pid_ <= 0) return;
    kill(pid_, SIGTERM);
    for (int i = 0; i < 100; ++i) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }
  ~Process() { Stop(); }

 private:
  pid_t pid_ = -1;
};

struct Result {
  int rc = -1;
  std::string out, err;
};

class ClientE2E : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const fs::path bin = Env("POTAMOI_BINARY_DIR"), src = Env("POTAMOI_SOURCE_DIR");
    if (bin.empty() || src.empty()) return Skip("POTAMOI_BINARY_DIR / POTAMOI_SOURCE_DIR unset");
    dir_ = fs::temp_directory_path() / ("potamoi_client_e2e_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    client_ = bin / "client/potamoi-client";
    const fs::path synth = bin / "tools/synth/potamoi-synth";
    if (!fs::exists(client_)) return Skip("potamoi-client not built");
    if (!fs::exists(synth)) return Skip("potamoi-synth not built");
    if (Shell(Quote(synth) + " generate --out " + Quote(dataset().string()) +
              " --num 6 --width 320 --height 180 --seed 3")
            .rc != 0) {
      failed_setup_ = "potamoi-synth generate failed";
      return;
    }
    std::vector<std::string> server = ServerCommand(bin, src);
    if (server.empty()) return;  // skip_reason_ or failed_setup_ says why
    server_cmd_ = server;
    port_ = FreePort();
    server.push_back("--listen=127.0.0.1:" + std::to_string(port_));
    server.push_back("--metrics-listen=127.0.0.1:0");
    server_ = new Process;
    if (!server_->Start(server, dir_ / "server.log")) {
      failed_setup_ = "cannot start the server; log:\n" + ReadFile(dir_ / "server.log");
      return;
    }
    // Ready when `info` answers (bounded: 60 s).
    for (int i = 0; i < 120; ++i) {
      if (!server_->Running()) break;
      if (Client("--retries 1 info --compact").rc == 0) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    failed_setup_ = "server did not come up; log:\n" + ReadFile(dir_ / "server.log");
  }

  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
    if (!dir_.empty() && Env("POTAMOI_KEEP_TEST_DIR").empty()) fs::remove_all(dir_);
  }

  void SetUp() override {
    if (!skip_reason_.empty()) GTEST_SKIP() << skip_reason_;
    ASSERT_TRUE(failed_setup_.empty()) << failed_setup_;
  }

  // The real daemon with an exported tiny model where it is built; the fake one only where
  // it is not, or when asked for. A failed export fails the suite instead of quietly
  // testing the fake daemon.
  static std::vector<std::string> ServerCommand(const fs::path& bin, const fs::path& src) {
    const std::string want = Env("POTAMOI_CLIENT_E2E_SERVER");
    const fs::path real = bin / "server/potamoi-server", fake = bin / "server/potamoi-server-fake";
    if (want != "fake" && fs::exists(real)) {
      const fs::path model = dir_ / "tiny.safetensors";
      const Result r =
          Shell("cd " + Quote(src.string()) +
                " && timeout 600 /usr/bin/python3 tools/reference/export.py --config tiny"
                // A serving threshold other than the 0.25 default, so that a test can tell
                // the model's own from the default.
                " --random-init --seed 1 --score-threshold 0.2 --out " +
                Quote(model.string()));
      if (r.rc == 0 && fs::exists(model)) {
        server_kind_ = "real";
        return {real.string(),        "--model=" + model.string(),
                "--instances=1",      "--threads-per-instance=1",
                "--max-batch-size=4", "--max-queue-delay-us=2000"};
      }
      failed_setup_ = "tools/reference/export.py failed: " + r.err;
      return {};
    }
    if (want != "real" && fs::exists(fake)) {
      server_kind_ = "fake";
      return {fake.string(), "--model=fake:batch_ms=5,sample_ms=1", "--max-batch-size=4",
              "--max-queue-delay-us=2000"};
    }
    skip_reason_ = "no potamoi-server / potamoi-server-fake binary";
    return {};
  }

  static void Skip(const std::string& why) { skip_reason_ = why; }

  static Result Shell(const std::string& cmd) {
    static int n = 0;
    const fs::path out = dir_ / ("cmd" + std::to_string(n) + ".out");
    const fs::path err = dir_ / ("cmd" + std::to_string(n++) + ".err");
    Result r;
    const int status =
        std::system((cmd + " > " + Quote(out.string()) + " 2> " + Quote(err.string())).c_str());
    r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = ReadFile(out);
    r.err = ReadFile(err);
    return r;
  }

  // potamoi-client with the server as target, bounded to 120 s.
  static Result Client(const std::string& args, const std::string& global = "") {
    return Shell("timeout 120 " + Quote(client_.string()) +
                 " --target 127.0.0.1:" + std::to_string(port_) + " " + global + " " + args);
  }

  // `stream` of the dataset's train split against a misbehaving server (bounded: a hang
  // is rc 124, not a stuck test).
  static Result StreamAgainst(const std::string& target, const std::string& args) {
    return Shell("timeout 60 " + Quote(client_.string()) + " --target " + target +
                 " stream --dataset " + Quote(dataset().string()) + " --split train " + args);
  }

  // `stream --count N --fps 50 --drain-s 5 --quiet --json` against a server misbehaving
  // as `behaviour`, with the JSON summary it wrote (empty when it wrote none).
  static std::pair<Result, Json> StreamSummaryAgainst(
      potamoi::client::testing::MisbehavingStreamServer::Behaviour behaviour, int count,
      const std::string& name) {
    potamoi::client::testing::MisbehavingStreamServer server(behaviour);
    const fs::path json = dir_ / (name + ".json");
    Result r = StreamAgainst(server.target(), "--count " + std::to_string(count) +
                                                  " --fps 50 --drain-s 5 --quiet --json " +
                                                  Quote(json.string()));
    const std::string text = ReadFile(json);
    return {r, text.empty() ? Json() : Json::parse(text)};
  }

  static fs::path dataset() { return dir_ / "ds"; }
  // The first sample id of the dataset's train split (potamoi-synth scales the splits; six
  // samples put most in train).
  static std::string FirstSample() {
    std::ifstream in(dataset() / "splits/train.txt");
    std::string id;
    std::getline(in, id);
    return id;
  }

  static inline fs::path dir_, client_;
  static inline int port_ = 0;
  static inline Process* server_ = nullptr;
  static inline std::string skip_reason_, failed_setup_, server_kind_;
  static inline std::vector<std::string> server_cmd_;
};

TEST_F(ClientE2E, InfoDescribesTheModel) {
  Result r = Client("info --compact");
  ASSERT_EQ(r.rc, 0) << r.err;
  Json j = Json::parse(r.out);
  EXPECT_TRUE(j.contains("name")) << r.out;
  EXPECT_GT(j["input_width"].get<int>(), 0) << r.out;
}

TEST_F(ClientE2E, GroundDatasetSampleWithOverlay) {
  const fs::path png = dir_ / "ground.png";
  Result r = Client("ground --dataset " + Quote(dataset().string()) + " --sample " + FirstSample() +
                    " --overlay " + Quote(png.string()));
  ASSERT_EQ(r.rc, 0) << r.err;
  Json j = Json::parse(r.out);
  EXPECT_TRUE(j.contains("timings")) << r.out;
  EXPECT_EQ(j["request_id"], FirstSample());
  cv::Mat img = cv::imread(png.string());
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 320);
  EXPECT_EQ(img.rows, 180);
}

TEST_F(ClientE2E, GroundFromFiles) {
  const std::string frame = FirstSample().substr(0, FirstSample().find('_'));
  const fs::path d = dataset();
  Result r = Client("ground --image " + Quote((d / "image" / (frame + ".jpg")).string()) +
                    " --radar " + Quote((d / "radar" / (frame + ".csv")).string()) + " --calib " +
                    Quote((d / "calib" / (frame + ".txt")).string()) +
                    " --prompt 'the boat on the left' --compact --mask-output per-target"
                    " --score-threshold 0.001");
  ASSERT_EQ(r.rc, 0) << r.err;
  const Json answer = Json::parse(r.out);
  // What the flags asked for reached the answer: a mask per target, and the radar file's
  // points (in a box or dropped outside the frame; with the fake daemon, which reads no
  // points, only the masks can show).
  ASSERT_FALSE(answer["targets"].empty()) << r.out;
  int64_t points = answer["radar_points_dropped"].get<int64_t>();
  for (const Json& t : answer["targets"]) {
    ASSERT_TRUE(t.contains("mask")) << t.dump();
    EXPECT_FALSE(t["mask"]["counts"].get<std::string>().empty()) << t.dump();
    EXPECT_GT(t["mask"]["width"].get<int64_t>(), 0) << t.dump();
    points += t["radar_point_count"].get<int64_t>();
  }
  if (server_kind_ == "real") {
    EXPECT_GT(points, 0) << r.out;
  }
  // Radar without calibration is refused before any request, as a usage error.
  r = Client("ground --image " + Quote((d / "image" / (frame + ".jpg")).string()) + " --radar " +
             Quote((d / "radar" / (frame + ".csv")).string()) + " --prompt x");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--calib"), std::string::npos) << r.err;
}

// The prompt-check flags reach the daemon: "the boat on the left" names one target and the
// left third, so with the checks on (the default) some of the many low-score boxes are
// marked beyond the count and outside the third; --count-check off --position-check off
// marks none.
TEST_F(ClientE2E, PromptCheckFlagsTurnTheChecksOff) {
  if (server_kind_ != "real") GTEST_SKIP() << "the fake daemon runs no prompt checks";
  const std::string frame = FirstSample().substr(0, FirstSample().find('_'));
  const std::string ground = "ground --image " +
                             Quote((dataset() / "image" / (frame + ".jpg")).string()) +
                             " --prompt 'the boat on the left' --score-threshold 0.001 --compact";
  const auto marked = [](const Result& r, const char* flag) {
    const Json answer = Json::parse(r.out);  // kept: a range-for over a temporary's member dangles
    int n = 0;
    for (const Json& t : answer["targets"]) n += t.value(flag, false);
    return n;
  };
  const Result on = Client(ground);
  ASSERT_EQ(on.rc, 0) << on.err;
  ASSERT_GT(Json::parse(on.out)["targets"].size(), 1u) << on.out;
  EXPECT_GT(marked(on, "beyond_count"), 0) << on.out;
  EXPECT_GT(marked(on, "position_mismatch"), 0) << on.out;
  const Result off = Client(ground + " --count-check off --position-check off");
  ASSERT_EQ(off.rc, 0) << off.err;
  EXPECT_EQ(marked(off, "beyond_count"), 0) << off.out;
  EXPECT_EQ(marked(off, "position_mismatch"), 0) << off.out;
  EXPECT_EQ(Client(ground + " --color-check maybe").rc, 2);  // a usage error
  // Without the nested-box suppression no score is lowered below the cut: as many or more.
  const Result unnested = Client(ground + " --nested off");
  ASSERT_EQ(unnested.rc, 0) << unnested.err;
  EXPECT_GE(Json::parse(unnested.out)["targets"].size(), Json::parse(on.out)["targets"].size());
  EXPECT_EQ(Client(ground + " --nested maybe").rc, 2);
}

// Inputs the client cannot send are refused with what is wrong, before any request.
TEST_F(ClientE2E, GroundRefusesUnusableInputsSayingWhy) {
  const fs::path empty = dir_ / "empty.jpg";
  std::ofstream(empty).close();
  const fs::path image =
      dataset() / "image" / (FirstSample().substr(0, FirstSample().find('_')) + ".jpg");
  struct Case {
    std::string args, message;
  };
  const std::vector<Case> cases = {
      {"--image " + Quote(empty.string()) + " --prompt boat", "empty file, not a JPEG or PNG"},
      {"--image " + Quote(dir_.string()) + " --prompt boat", "is a directory"},
      {"--image " + Quote(image.string()) + " --radar " + Quote(dir_.string()) + " --calib " +
           Quote(dir_.string()) + " --prompt boat",
       "is a directory"},
      // (sh has no $'...': printf writes the bytes) a stray 0xff, and a UTF-16 surrogate.
      {"--image " + Quote(image.string()) + " --prompt \"$(printf 'boat\\377')\"",
       "not valid UTF-8"},
      {"--image " + Quote(image.string()) + " --prompt \"$(printf '\\355\\240\\200')\"",
       "not valid UTF-8"},
  };
  for (const Case& c : cases) {
    Result r = Client("ground " + c.args);
    EXPECT_NE(r.rc, 0) << c.args;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << ": " << r.err;
    EXPECT_EQ(r.err.find("INTERNAL"), std::string::npos) << c.args << ": " << r.err;
  }
  // Valid multi-byte text passes the check.
  Result ok =
      Client("ground --image " + Quote(image.string()) + " --prompt 'das Boot am Ufer, ça'");
  EXPECT_EQ(ok.rc, 0) << ok.err;
}

TEST_F(ClientE2E, EvalPredictionsRoundTripAndMatchPython) {
  const fs::path preds = dir_ / "preds.jsonl", j1 = dir_ / "eval1.json", j2 = dir_ / "eval2.json";
  // The fake backend answers masks at a fixed 640x480, whatever the image: skip them.
  const std::string masks = server_kind_ == "fake" ? " --mask-output none" : "";
  Result r =
      Client("eval --dataset " + Quote(dataset().string()) + " --split train --predictions " +
             Quote(preds.string()) + " --json " + Quote(j1.string()) + masks);
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("AP50-95"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sentence pattern"), std::string::npos) << r.out;
  // Offline scoring of the same file gives the same report.
  r = Shell(Quote(client_.string()) + " eval --dataset " + Quote(dataset().string()) +
            " --split train --from-predictions " + Quote(preds.string()) + " --json " +
            Quote(j2.string()));
  ASSERT_EQ(r.rc, 0) << r.err;
  Json a = Json::parse(ReadFile(j1)), b = Json::parse(ReadFile(j2));
  EXPECT_EQ(a["report"], b["report"]);
  // A dataset path that is not UTF-8 (Linux allows any bytes) is written with U+FFFD in
  // its place: the JSON writer threw, and no --json file came out.
  const fs::path latin1 = dir_ / "caf\xe9";
  fs::remove(latin1);
  fs::create_directory_symlink(dataset(), latin1);
  r = Shell(Quote(client_.string()) + " eval --dataset " + Quote(latin1.string()) +
            " --split train --from-predictions " + Quote(preds.string()) + " --json " +
            Quote((dir_ / "latin1.json").string()));
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(Json::parse(ReadFile(dir_ / "latin1.json"))["dataset"].get<std::string>().find(
                "caf\xef\xbf\xbd"),
            std::string::npos);
  EXPECT_EQ(b["report"]["radar"]["min_score"], 0.25);
  // --radar-min-score 0 asks the server for the model's own cut, even for a file.
  const fs::path j3 = dir_ / "eval3.json";
  r = Client("eval --dataset " + Quote(dataset().string()) + " --split train --from-predictions " +
             Quote(preds.string()) + " --radar-min-score 0 --json " + Quote(j3.string()));
  ASSERT_EQ(r.rc, 0) << r.err;
  Result info = Client("info --compact");
  ASSERT_EQ(info.rc, 0) << info.err;
  EXPECT_NEAR(Json::parse(ReadFile(j3))["report"]["radar"]["min_score"].get<double>(),
              Json::parse(info.out)["score_threshold"].get<double>(), 1e-6);
  // ... and the Python reference agrees on it.
  const std::string src = Env("POTAMOI_SOURCE_DIR");
  r = Shell(
      "cd " + Quote(src) +
      " && PYTHONPATH=tools/reference timeout 120 /usr/bin/python3 -c '"
      "import sys; from potamoi_ref import metrics as M; "
      "r, _ = M.score_predictions(sys.argv[1], sys.argv[2], \"train\"); print(M.to_json(r))' " +
      Quote(preds.string()) + " " + Quote(dataset().string()));
  ASSERT_EQ(r.rc, 0) << r.err;
  Json py = Json::parse(r.out);
  for (const char* k : {"ap50", "ap50_95", "ar50_95", "miou"}) {
    const Json& c = b["report"]["overall"][k];
    const Json& p = py["overall"][k];
    ASSERT_EQ(c.is_null(), p.is_null()) << k;
    if (!p.is_null()) {
      EXPECT_NEAR(c.get<double>(), p.get<double>(), 1e-9) << k;
    }
  }
}

TEST_F(ClientE2E, BenchClosedLoopSweepWritesCsvJsonAndPlot) {
  const fs::path csv = dir_ / "b.csv", json = dir_ / "b.json", png = dir_ / "b.png";
  Result r = Client(
      "bench --dataset " + Quote(dataset().string()) +
      " --split train -c 1,2"
      " --warmup-s 0.3 --window-s 0.5 --max-windows 3 --max-duration-s 4 --slo-ms 5000"
      " --csv " +
      Quote(csv.string()) + " --json " + Quote(json.string()) + " --plot " + Quote(png.string()));
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("| c=1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| c=2"), std::string::npos) << r.out;
  Json j = Json::parse(ReadFile(json));
  ASSERT_EQ(j["levels"].size(), 2u);
  for (const Json& l : j["levels"]) {
    EXPECT_GT(l["ok"].get<int>(), 0) << l.dump();
    EXPECT_GT(l["throughput_rps"].get<double>(), 0) << l.dump();
    EXPECT_GT(l["latency_ms"]["p50"].get<double>(), 0) << l.dump();
    EXPECT_LE(l["elapsed_s"].get<double>(), 4 + 6) << l.dump();  // bound + drain
  }
  EXPECT_NE(ReadFile(csv).find("throughput_rps"), std::string::npos);
  EXPECT_FALSE(cv::imread(png.string()).empty());
}

TEST_F(ClientE2E, BenchOpenLoopPoissonAndRequestBound) {
  const fs::path json = dir_ / "open.json";
  Result r = Client("bench --dataset " + Quote(dataset().string()) +
                    " --split train --rate 20"
                    " --arrivals poisson --warmup-s 0.2 --window-s 0.5 --max-windows 2"
                    " --max-duration-s 3 --max-requests 30 --json " +
                    Quote(json.string()));
  ASSERT_EQ(r.rc, 0) << r.err;
  Json l = Json::parse(ReadFile(json))["levels"][0];
  EXPECT_EQ(l["mode"], "open");
  EXPECT_LE(l["sent"].get<int>(), 30) << l.dump();
  EXPECT_GT(l["ok"].get<int>(), 0) << l.dump();
}

TEST_F(ClientE2E, BenchStreamModeAndSynthetic) {
  const fs::path json = dir_ / "stream.json";
  Result r = Client("bench --mode stream --dataset " + Quote(dataset().string()) +
                    " --split train -c 2 --drop-policy queue --warmup-s 0.2 --window-s 0.5"
                    " --max-windows 2 --max-duration-s 3 --json " +
                    Quote(json.string()));
  ASSERT_EQ(r.rc, 0) << r.err;
  Json l = Json::parse(ReadFile(json))["levels"][0];
  EXPECT_GT(l["ok"].get<int>(), 0) << l.dump();
  r = Client(
      "bench --synthetic 2 --synth-width 160 --synth-height 96 -c 1 --warmup-s 0.2"
      " --window-s 0.5 --max-windows 2 --max-duration-s 3");
  if (r.rc != 0 && r.err.find("without the synthetic generator") != std::string::npos) {
    GTEST_SKIP() << "built without tools_synth";
  }
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("synthetic"), std::string::npos) << r.out;
}

TEST_F(ClientE2E, StreamLatestAndQueueWithOverlays) {
  const fs::path overlays = dir_ / "frames";
  Result r = Client("stream --dataset " + Quote(dataset().string()) +
                    " --split train --fps 20"
                    " --drop-policy latest --overlay-dir " +
                    Quote(overlays.string()));
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("latency ms"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| frames"), std::string::npos) << r.out;
  size_t pngs = 0;
  for (const auto& e : fs::directory_iterator(overlays)) pngs += e.path().extension() == ".png";
  EXPECT_GT(pngs, 0u);
  const fs::path json = dir_ / "stream_q.json";
  r = Client("stream --dataset " + Quote(dataset().string()) +
             " --split train --fps 50 --count 12"
             " --drop-policy queue --quiet --json " +
             Quote(json.string()));
  ASSERT_EQ(r.rc, 0) << r.err;
  Json j = Json::parse(ReadFile(json));
  ASSERT_EQ(j["frames"].size(), 12u);
  for (const Json& f : j["frames"]) EXPECT_TRUE(f["answered"].get<bool>()) << f.dump();
}

// A server that takes the frames and never answers: `stream` waits --drain-s after the
// last one, then cancels and fails, counting them unanswered (it used to wait forever).
TEST_F(ClientE2E, StreamGivesUpOnAServerThatStopsAnswering) {
  using Server = potamoi::client::testing::MisbehavingStreamServer;
  Server silent(Server::Behaviour::kNeverAnswer);
  const fs::path json = dir_ / "stream_silent.json";
  Result r = StreamAgainst(
      silent.target(), "--count 3 --fps 50 --drain-s 0.5 --quiet --json " + Quote(json.string()));
  EXPECT_EQ(r.rc, 1) << r.out << r.err;
  EXPECT_NE(r.err.find("3 of 3 frames unanswered"), std::string::npos) << r.err;
  const Json j = Json::parse(ReadFile(json));
  EXPECT_EQ(j["frames_sent"], 3);
  EXPECT_EQ(j["unanswered"], 3);
}

// Every frame answered but the stream held open: `stream` cancels it --drain-s after the
// last answer and fails saying so (Finish used to wait forever).
TEST_F(ClientE2E, StreamGivesUpOnAServerThatNeverEndsTheStream) {
  using Server = potamoi::client::testing::MisbehavingStreamServer;
  Server holding(Server::Behaviour::kAnswerButNeverClose);
  Result r = StreamAgainst(holding.target(), "--count 3 --fps 50 --drain-s 0.5 --quiet");
  EXPECT_EQ(r.rc, 1) << r.out << r.err;
  EXPECT_NE(r.err.find("every frame was answered, but the server did not end the stream"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.out.find("|      3 |        3 |"), std::string::npos) << r.out;
}

// A repeated answer counts once: the frames still unanswered are waited for (the count
// used to reach the total early, and the stream hung without its half-close).
TEST_F(ClientE2E, StreamCountsARepeatedAnswerOnce) {
  using Server = potamoi::client::testing::MisbehavingStreamServer;
  const auto [r, j] = StreamSummaryAgainst(Server::Behaviour::kAnswerTwice, 4, "stream_twice");
  EXPECT_EQ(r.rc, 0) << r.out << r.err;
  EXPECT_EQ(j["frames_sent"], 4);
  EXPECT_EQ(j["answered"], 4);
}

// Every frame answered with an error: nothing was grounded, so the command fails with
// the first error's code and message (it used to exit 0), after writing its summary.
TEST_F(ClientE2E, StreamFailsWhenEveryAnswerIsAnError) {
  using Server = potamoi::client::testing::MisbehavingStreamServer;
  const auto [r, j] =
      StreamSummaryAgainst(Server::Behaviour::kAnswerWithErrors, 3, "stream_errors");
  EXPECT_EQ(r.rc, 1) << r.out << r.err;
  EXPECT_NE(r.err.find("INVALID_ARGUMENT: GroundStream: no frame grounded, 3 of 3 answers are "
                       "errors; the first, frame 1: image: cannot decode (on purpose)"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(j["errors"], 3);
  EXPECT_EQ(j["ok"], 0);
}

// A server that stops reading: the writes back up, and `stream` cancels --drain-s after the
// last one the server took instead of blocking in a write forever.
TEST_F(ClientE2E, StreamGivesUpOnAServerThatStopsReading) {
  using Server = potamoi::client::testing::MisbehavingStreamServer;
  Server deaf(Server::Behaviour::kStopReading);
  Result r = StreamAgainst(deaf.target(), "--count 2000 --fps 1000 --drain-s 0.5 --quiet");
  EXPECT_EQ(r.rc, 1) << r.out << r.err;
  EXPECT_NE(r.err.find("the server took no frame for --drain-s"), std::string::npos) << r.err;
}

// A server that ends the stream UNAVAILABLE (as a drain does) with frames still to send:
// `stream` reopens it on the next target and sends the rest there; the frames the first
// server took and left unanswered count unanswered, and the command succeeds. With
// --reopen 0 it fails UNAVAILABLE as before.
TEST_F(ClientE2E, StreamReopensOnTheNextTargetWhenTheServerEndsIt) {
  using Server = potamoi::client::testing::MisbehavingStreamServer;
  Server breaking(Server::Behaviour::kBreakWithFramesPending, /*break_after=*/3);
  Server good(Server::Behaviour::kAnswer);
  const fs::path json = dir_ / "stream_reopen.json";
  // The first stream goes to the first --target (round-robin starts there). At 5 fps the
  // break is seen long before the frames still to send: a frame or two may have gone out
  // into the ended stream (sent, never read); those are the unanswered ones, and the good
  // server got and answered the rest.
  Result r = StreamAgainst(breaking.target() + " --target " + good.target() + " --backoff-ms 10",
                           "--count 10 --fps 5 --drain-s 5 --quiet --json " + Quote(json.string()));
  ASSERT_EQ(r.rc, 0) << r.out << r.err;
  EXPECT_NE(r.err.find("reopening (1 of 3)"), std::string::npos) << r.err;
  const Json j = Json::parse(ReadFile(json));
  EXPECT_EQ(j["reopened"], 1);
  EXPECT_EQ(j["frames_sent"], 10);
  EXPECT_EQ(breaking.frames(), 3);
  EXPECT_GE(good.frames(), 1);
  EXPECT_LE(good.frames(), 7);
  EXPECT_EQ(j["answered"].get<int>(), good.frames());
  EXPECT_EQ(j["unanswered"].get<int>(), 10 - good.frames());
  EXPECT_EQ(good.streams(), 1);

  // The frames left after a reopen keep to --fps from then on, instead of going out in one
  // burst because the 600 ms backoff made them all late: 50 ms a frame at 20 fps between the
  // good server's first frame and its last (half that asserted: a lower bound only).
  Server breaking_early(Server::Behaviour::kBreakWithFramesPending, /*break_after=*/3);
  Server paced(Server::Behaviour::kAnswer);
  const fs::path paced_json = dir_ / "stream_reopen_paced.json";
  r = StreamAgainst(breaking_early.target() + " --target " + paced.target() + " --backoff-ms 600",
                    "--count 10 --fps 20 --drain-s 5 --quiet --json " + Quote(paced_json.string()));
  ASSERT_EQ(r.rc, 0) << r.out << r.err;
  double first_ms = -1, last_ms = -1;
  uint64_t first_seq = 0, last_seq = 0;
  const Json paced_summary = Json::parse(ReadFile(paced_json));
  for (const Json& f : paced_summary["frames"]) {
    if (!f["answered"].get<bool>()) continue;
    if (first_ms < 0) {
      first_ms = f["sent_ms"].get<double>();
      first_seq = f["sequence"].get<uint64_t>();
    }
    last_ms = f["sent_ms"].get<double>();
    last_seq = f["sequence"].get<uint64_t>();
  }
  ASSERT_GE(last_seq, first_seq + 4) << ReadFile(paced_json);
  EXPECT_GE(last_ms - first_ms, 0.5 * 50.0 * static_cast<double>(last_seq - first_seq))
      << ReadFile(paced_json);

  Server breaking_again(Server::Behaviour::kBreakWithFramesPending, /*break_after=*/2);
  r = StreamAgainst(breaking_again.target(), "--count 6 --fps 20 --reopen 0 --quiet");
  EXPECT_EQ(r.rc, 1) << r.out << r.err;
  EXPECT_NE(r.err.find("UNAVAILABLE"), std::string::npos) << r.err;
  EXPECT_EQ(breaking_again.streams(), 1);
}

// A stream carries one calibration (its config's): frames with another are refused up
// front instead of having their radar projected with the first frame's.
TEST_F(ClientE2E, StreamRefusesFramesWithDifferentCalibrations) {
  const std::string frame = FirstSample().substr(0, FirstSample().find('_'));
  const fs::path frames = dir_ / "two_rigs";
  fs::create_directories(frames);
  for (const char* stem : {"a", "b"}) {
    fs::copy_file(dataset() / "image" / (frame + ".jpg"), frames / (std::string(stem) + ".jpg"),
                  fs::copy_options::overwrite_existing);
  }
  fs::copy_file(dataset() / "calib" / (frame + ".txt"), frames / "a.txt",
                fs::copy_options::overwrite_existing);
  std::ofstream(frames / "b.txt") << "t_camera_radar: 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n"
                                     "camera_projection: 100 0 160 0 0 100 90 0 0 0 1 0\n";
  Result r = Client("stream --frames-dir " + Quote(frames.string()) + " --prompt boats --quiet");
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("frame 'b' has another calibration than 'a'"), std::string::npos) << r.err;
}

// With two --target values the calls alternate between them: each of two counting servers
// gets half of a sequential eval's requests (one more at most). A dns:/// name works as a target
// too.
TEST_F(ClientE2E, RoundRobinOverTwoTargetsAndDnsName) {
  potamoi::client::testing::CountingGroundServer a, b;
  Result r = Shell("timeout 60 " + Quote(client_.string()) + " --target " + a.target() +
                   " --target " + b.target() + " --retries 1 eval --dataset " +
                   Quote(dataset().string()) + " --split train --concurrency 1 --mask-output none");
  EXPECT_GE(a.calls(), 1) << r.out << r.err;
  EXPECT_GE(b.calls(), 1) << r.out << r.err;
  EXPECT_LE(std::abs(a.calls() - b.calls()), 1) << a.calls() << " vs " << b.calls();
  r = Shell("timeout 60 " + Quote(client_.string()) +
            " --target dns:///localhost:" + std::to_string(port_) + " info --compact");
  EXPECT_EQ(r.rc, 0) << r.err;
}

// A retry goes to the next target even while other threads share the round-robin: with
// one dead target of two, every request of a concurrent eval is answered.
TEST_F(ClientE2E, RetriesMoveOnToTheNextTargetUnderConcurrency) {
  Result r = Shell("timeout 60 " + Quote(client_.string()) + " --target 127.0.0.1:" +
                   std::to_string(FreePort()) + " --target 127.0.0.1:" + std::to_string(port_) +
                   " --retries 2 --backoff-ms 1 eval --dataset " + Quote(dataset().string()) +
                   " --split train --concurrency 4 --mask-output none");
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.err.find("failed"), std::string::npos) << r.err;
}

// Float options refuse NaN, bench windows must be positive and at most an hour (as
// --max-duration-s), limits non-negative and a score threshold below 1 (the server
// refuses 1): usage errors (exit 2).
TEST_F(ClientE2E, FloatOptionsRefuseNanZeroWindowsAndOutOfRangeScores) {
  for (const std::string& args :
       {"stream --dataset " + Quote(dataset().string()) + " --fps nan",
        "bench --dataset " + Quote(dataset().string()) + " --window-s 0",
        "bench --dataset " + Quote(dataset().string()) + " --warmup-s nan",
        "bench --dataset " + Quote(dataset().string()) + " --warmup-s 1e12",
        "bench --dataset " + Quote(dataset().string()) + " --window-s 1e12",
        "ground --dataset " + Quote(dataset().string()) + " --sample " + FirstSample() +
            " --score-threshold nan",
        "ground --dataset " + Quote(dataset().string()) + " --sample " + FirstSample() +
            " --score-threshold 1",
        // Checked as the float sent: rounds to 1 (the server refuses it) or to 0 (the model's).
        "ground --dataset " + Quote(dataset().string()) + " --sample " + FirstSample() +
            " --score-threshold 0.99999999",
        "eval --dataset " + Quote(dataset().string()) + " --score-threshold 1e-50",
        // The server's limit, refused before any request.
        "bench --dataset " + Quote(dataset().string()) + " --max-targets 301",
        "eval --dataset " + Quote(dataset().string()) + " --radar-min-score nan",
        "eval --dataset " + Quote(dataset().string()) + " --limit -1",
        "bench --dataset " + Quote(dataset().string()) + " --limit -2"}) {
    Result r = Client(args);
    EXPECT_EQ(r.rc, 2) << args << ": " << r.err;
  }
}

// Flag combinations that only the command can check are usage errors too: exit 2 with
// the message and the --help hint, before any connection (the target here is dead).
TEST_F(ClientE2E, FlagCombinationsAreUsageErrors) {
  const std::string ds = Quote(dataset().string());
  const std::string dead_client =
      "timeout 60 " + Quote(client_.string()) + " --target 127.0.0.1:" + std::to_string(FreePort());
  // A frame with radar points and no calibration, refused before the frame is read.
  const fs::path radar_frames = dir_ / "radar_frames";
  fs::create_directories(radar_frames);
  for (const char* name : {"a.png", "a.csv"}) std::ofstream(radar_frames / name) << "x";
  for (const auto& [args, message] : std::vector<std::pair<std::string, std::string>>{
           {"ground --dataset " + ds, "--dataset and --sample go together"},
           {"ground --image x.png", "--prompt is required with --image"},
           {"ground --image x.png --prompt boat --radar r.csv", "--radar needs --calib"},
           {"bench --image x.png --prompt boat --radar r.csv", "--radar needs --calib"},
           {"ground", "give --image or --dataset/--sample"},
           {"stream --dataset " + ds + " --synthetic 2", "give exactly one input source"},
           {"bench --frames-dir " + ds, "--frames-dir needs --prompt"},
           {"bench --dataset " + ds + " -c 1,2.5", "--concurrency must be integers"},
           {"bench --dataset " + ds + " -c 1e10", "--concurrency must be integers"},
           {"eval --dataset " + ds + " --predictions " +
                Quote((dir_ / "no-such-dir/p.jsonl").string()),
            "no-such-dir does not exist"},
           {"bench --dataset " + ds + " -c 4:1", "--concurrency: "},
           {"bench --dataset " + ds + " --rate 0", "--rate: "},
           {"bench --synthetic 2 --synth-width 8", "--synth-width/--synth-height"},
           {"bench --dataset " + ds + " --mode stream -r 5 --streams 4 --max-inflight 2",
            "exceeds --max-inflight 2"},
           {"--ca ca.pem info", "--ca, --cert, --key and --tls-server-name need --tls"},
           {"--tls-server-name api.example info", "and --tls-server-name need --tls"},
           // gRPC aborts a call whose metadata has such a byte: the client crashed.
           {"--token 'caf\xc3\xa9' info", "--token: the token has a byte outside printable ASCII"},
           {"--token 'a\tb' info", "outside printable ASCII at offset 1"},
           {"bench --frames-dir " + Quote(radar_frames.string()) + " --prompt boat",
            "radar without a calibration"},
           {"--tls --cert c.pem info", "--cert and --key must be given together"}}) {
    Result r = Shell(dead_client + " " + args);
    EXPECT_EQ(r.rc, 2) << args << ": " << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << args << ": " << r.err;
    EXPECT_NE(r.err.find("Run with --help"), std::string::npos) << args << ": " << r.err;
    EXPECT_EQ(r.err.find("UNAVAILABLE"), std::string::npos) << args << ": " << r.err;
  }
}

TEST_F(ClientE2E, UnavailableIsRetriedThenReported) {
  const int dead = FreePort();
  const auto start = std::chrono::steady_clock::now();
  Result r = Shell("timeout 60 " + Quote(client_.string()) + " --target 127.0.0.1:" +
                   std::to_string(dead) + " --retries 3 --backoff-ms 20 --deadline-ms 3000 info");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("UNAVAILABLE"), std::string::npos) << r.err;
  EXPECT_LT(s, 10);
}

// --wait-ready-ms: a client started before its server gets its answer once the model is
// loaded, with no request lost to FAILED_PRECONDITION or UNAVAILABLE.
TEST_F(ClientE2E, WaitReadyWaitsForAServerStartedLater) {
  const int port = FreePort();
  auto client = std::async(std::launch::async, [&] {
    return Shell("timeout 100 " + Quote(client_.string()) + " --target 127.0.0.1:" +
                 std::to_string(port) + " --retries 1 --wait-ready-ms 90000 ground --dataset " +
                 Quote(dataset().string()) + " --sample " + FirstSample() + " --compact");
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  std::vector<std::string> cmd = server_cmd_;
  cmd.push_back("--listen=127.0.0.1:" + std::to_string(port));
  cmd.push_back("--metrics-listen=127.0.0.1:0");
  Process late;
  ASSERT_TRUE(late.Start(cmd, dir_ / "server_late.log"));
  const Result r = client.get();
  EXPECT_EQ(r.rc, 0) << r.err << "\n" << ReadFile(dir_ / "server_late.log");
  ASSERT_NO_THROW(Json::parse(r.out)) << r.out;
  EXPECT_EQ(Json::parse(r.out)["request_id"], FirstSample());
  late.Stop();
}

TEST_F(ClientE2E, WaitReadyGivesUpOnADeadTarget) {
  const int dead = FreePort();
  const auto start = std::chrono::steady_clock::now();
  const Result r = Shell("timeout 60 " + Quote(client_.string()) + " --target 127.0.0.1:" +
                         std::to_string(dead) + " --wait-ready-ms 1500 info");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("not serving within 1500 ms"), std::string::npos) << r.err;
  EXPECT_GE(s, 1.4);
  EXPECT_LT(s, 10);
}

TEST_F(ClientE2E, TlsAndBearerToken) {
  const fs::path cert = dir_ / "cert.pem", key = dir_ / "key.pem";
  Result r = Shell(
      "timeout 60 openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost"
      " -addext subjectAltName=DNS:localhost,IP:127.0.0.1 -keyout " +
      Quote(key.string()) + " -out " + Quote(cert.string()));
  if (r.rc != 0) GTEST_SKIP() << "openssl failed: " << r.err;
  const int port = FreePort();
  std::vector<std::string> cmd = server_cmd_;
  cmd.push_back("--listen=127.0.0.1:" + std::to_string(port));
  cmd.push_back("--metrics-listen=127.0.0.1:0");
  cmd.push_back("--tls-cert=" + cert.string());
  cmd.push_back("--tls-key=" + key.string());
  cmd.push_back("--auth-token=s3cret");
  Process secure;
  ASSERT_TRUE(secure.Start(cmd, dir_ / "server_tls.log"));
  const std::string base = "timeout 60 " + Quote(client_.string()) +
                           " --target localhost:" + std::to_string(port) + " --tls --ca " +
                           Quote(cert.string());
  // Without the token, waiting for readiness fails at once rather than at the timeout.
  const auto start = std::chrono::steady_clock::now();
  r = Shell(base + " --wait-ready-ms 50000 info");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("UNAUTHENTICATED"), std::string::npos) << r.err;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 45);
  r = Shell(base + " --token s3cret --wait-ready-ms 60000 info --compact");
  ASSERT_EQ(r.rc, 0) << r.err << "\n" << ReadFile(dir_ / "server_tls.log");
  r = Shell(base + " --token s3cret ground --dataset " + Quote(dataset().string()) + " --sample " +
            FirstSample() + " --compact");
  EXPECT_EQ(r.rc, 0) << r.err;
  r = Shell(base + " --retries 1 info");  // no token
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("UNAUTHENTICATED"), std::string::npos) << r.err;
  r = Shell(base + " --token wrong --retries 1 info");
  EXPECT_EQ(r.rc, 1);
  // The token from a file (kept out of ps), or from the file its variable names.
  const fs::path token_file = dir_ / "client.token";
  std::ofstream(token_file) << "s3cret\n";
  r = Shell(base + " --token-file " + Quote(token_file.string()) + " --retries 1 info --compact");
  EXPECT_EQ(r.rc, 0) << r.err;
  r = Shell("POTAMOI_CLIENT_TOKEN_FILE=" + Quote(token_file.string()) + " " + base +
            " --retries 1 info --compact");
  EXPECT_EQ(r.rc, 0) << r.err;
  r = Shell(base + " --token s3cret --token-file " + Quote(token_file.string()) + " info");
  EXPECT_EQ(r.rc, 2) << "both is a usage error";
  EXPECT_NE(r.err.find("give --token or --token-file, not both"), std::string::npos) << r.err;
  r = Shell(base + " --token-file " + Quote((dir_ / "no-such.token").string()) + " info");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--token-file"), std::string::npos) << r.err;
  // A stream the server refuses reports the server's code, not CANCELLED.
  r = Shell(base + " --retries 1 stream --dataset " + Quote(dataset().string()) +
            " --split train --fps 100 -q");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("UNAUTHENTICATED"), std::string::npos) << r.err;
  // A bench whose every request would be refused stops before its sweep.
  r = Shell(base + " --token wrong bench --dataset " + Quote(dataset().string()) +
            " --split train -c 1 --max-duration-s 5 --no-progress");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("UNAUTHENTICATED"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("level"), std::string::npos) << r.out;
  // Plaintext against a TLS port does not get through.
  r = Shell("timeout 60 " + Quote(client_.string()) + " --target localhost:" +
            std::to_string(port) + " --token s3cret --retries 1 --deadline-ms 3000 info");
  EXPECT_EQ(r.rc, 1);
  secure.Stop();
}

TEST_F(ClientE2E, DeadlineExceeded) {
  Result r = Client("ground --dataset " + Quote(dataset().string()) + " --sample " + FirstSample(),
                    "--deadline-ms 1");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("DEADLINE_EXCEEDED"), std::string::npos) << r.err;
}

}  // namespace
