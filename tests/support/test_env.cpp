#include "support/test_env.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

namespace fs = std::filesystem;

namespace lidarq::test {

std::string data_path(const std::string& relative) {
  const char* env = std::getenv("LIDARQ_DATA_DIR");
  fs::path base = env && *env ? fs::path(env) : fs::path(LIDARQ_DATA_DIR);
  return (base / relative).lexically_normal().string();
}

bool have_data() { return fs::is_directory(data_path("")); }

RangeImage random_image(int rows, int cols, unsigned seed, int hole_every) {
  ImageGeometry g;
  g.rows = rows;
  g.cols = cols;
  RangeImage im = RangeImage::empty(g);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> r(2.0f, 60.0f), s(0.0f, 1.0f);
  for (std::size_t i = 0; i < im.range.size(); ++i) {
    im.range[i] = hole_every > 0 && i % hole_every == 0 ? 0.0f : r(rng);
    im.intensity[i] = s(rng);
  }
  return im;
}

MetricConfig cells_of(int a, int b) {
  MetricConfig c;
  c.cell_rows = a;
  c.cell_cols = b;
  return c;
}

std::unique_ptr<Scorer> make_checked_scorer(Backend backend,
                                            const std::shared_ptr<ValidationLog>& log) {
  ScorerOptions options;
  options.validation = log;
  auto scorer = make_scorer(backend, options);
  if (!scorer) {
    ADD_FAILURE() << "make_scorer(" << to_string(backend) << "): " << scorer.error().message;
    return nullptr;
  }
  return std::move(scorer).value();
}

void expect_no_validation_messages(const ValidationLog& log) {
  for (const auto& m : log.messages()) ADD_FAILURE() << "Vulkan validation: " << m;
}

static std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

CommandResult run_tool(const std::string& tool, const std::string& args) {
  static int counter = 0;
  fs::path dir = temp_dir();
  fs::path out = dir / ("cli" + std::to_string(counter) + ".out");
  fs::path err = dir / ("cli" + std::to_string(counter++) + ".err");
  // Every tool is built into the build directory's root, beside lidarq.
  const fs::path binary = fs::path(LIDARQ_CLI).parent_path() / tool;
  std::string cmd = "'" + binary.string() + "' " + args + " >'" + out.string() + "' 2>'" +
                    err.string() + "' </dev/null";
  int status = std::system(cmd.c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

std::string without_input_warnings(const std::string& err) {
  std::string out;
  std::size_t start = 0;
  while (start < err.size()) {
    std::size_t end = err.find('\n', start);
    end = end == std::string::npos ? err.size() : end + 1;
    const std::string line = err.substr(start, end - start);
    if (line.find("; once per run]") == std::string::npos) out += line;
    start = end;
  }
  return out;
}

CommandResult run_cli(const std::string& args) {
  return run_tool(fs::path(LIDARQ_CLI).filename().string(), args);
}

std::string temp_dir() {
  // Removed whole at exit by the static that holds the path. (An atexit handler registered
  // while the static was being made ran after its destructor, and removed a destroyed path.)
  struct Removed {
    fs::path dir;
    ~Removed() {
      std::error_code ec;
      if (!dir.empty()) fs::remove_all(dir, ec);
    }
  };
  static const Removed made = [] {
    std::string tmpl = (fs::temp_directory_path() / "lidarq-test-XXXXXX").string();
    // Never fall back to a shared directory: it is removed whole at exit.
    if (!mkdtemp(tmpl.data())) {
      std::fprintf(stderr, "test_env: cannot make a directory like %s\n", tmpl.c_str());
      std::exit(1);
    }
    return Removed{fs::path(tmpl)};
  }();
  return made.dir.string();
}

std::string fixture(const std::string& name) { return (fs::path(temp_dir()) / name).string(); }

}  // namespace lidarq::test
