// The online monitor: a one-frame mailbox, a staging thread (projection), a one-frame staged
// slot and a scoring thread with up to two frames in flight on the device (README.md says
// what overlaps and what is dropped when). Frames travel in Jobs that are never freed, each
// keeping its image and warnings for the next frame it carries; the staging thread projects
// with a Projector of its own (FrameReader), the scorer collects into a kept result, reports
// are filled in place and swapped through a ring, and used clouds go back to the producer
// (take_spare): steady frames allocate nothing.

#include "lidarq/monitor.hpp"

#include <algorithm>
#include <array>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "core/image_checks.hpp"
#include "lidarq/fallback_scorer.hpp"
#include "lidarq/frame_reader.hpp"
#include "lidarq/slot_ring.hpp"
#include "lidarq/trouble_map.hpp"

namespace lidarq {

namespace {

using Clock = std::chrono::steady_clock;

// Used clouds (and images) kept for take_spare: as many as the monitor holds at once before
// scoring (the mailbox's and the staging thread's).
constexpr std::size_t kSpares = 2;

// A frame on its way through the pipeline. Jobs are recycled: accept() sets every field anew,
// in the memory the job's earlier frames left (the image above all).
struct Job {
  uint64_t sequence = 0;
  double timestamp = 0.0;
  Clock::time_point submitted;
  bool is_cloud = false;   // submitted as a cloud, to project; else as an image
  PointCloud cloud;        // the submitted cloud until projected; empty otherwise
  SetupFrame frame;        // the image scored (projected or submitted), the input checks' findings
  std::chrono::nanoseconds projection{0};
  bool projection_failed = false;
  std::optional<Error> error;  // staging or start failed: the frame is reported as fault
  std::optional<Ticket> ticket;          // started on the scorer
  std::chrono::nanoseconds scoring{0};   // time inside the scorer's calls so far
  ImageGeometry geometry;                // of the image scored, for the trouble map
  std::array<double, kSectors> no_return{};  // measured before the image goes to the scorer
};

// Adds the time until it goes out of scope to `elapsed`.
struct Stopwatch {
  std::chrono::nanoseconds& elapsed;
  Clock::time_point t0 = Clock::now();
  ~Stopwatch() { elapsed += Clock::now() - t0; }
};

// Runs one scorer call, adding its time to `elapsed`.
template <class Call>
decltype(auto) timed(std::chrono::nanoseconds& elapsed, Call call) {
  const Stopwatch watch{elapsed};
  return call();
}

FrameEvidence evidence_of(const Result<FrameScore>& r) {
  if (!r.ok()) return {FrameEvidence::Kind::failed, 0.0};
  switch (r->status) {
    case FrameStatus::ok: return {FrameEvidence::Kind::scored, r->score.value_or(0.0)};
    case FrameStatus::no_returns: return {FrameEvidence::Kind::no_returns, 0.0};
    case FrameStatus::non_finite: return {FrameEvidence::Kind::non_finite, 0.0};
  }
  return {FrameEvidence::Kind::failed, 0.0};
}

// Keeps `used` among `spares` (reserved for kSpares) when `keep` and there is room; `used` is
// left empty either way.
template <class T>
void keep_spare(std::vector<T>& spares, bool keep, T& used) {
  if (keep && spares.size() < kSpares) spares.push_back(std::move(used));
  used = T{};
}

// Swaps the newest spare into `out`; false when there is none.
template <class T>
bool take_from(std::vector<T>& spares, T& out) {
  if (spares.empty()) return false;
  std::swap(out, spares.back());
  spares.pop_back();
  return true;
}

}  // namespace

struct Monitor::Impl {
  MonitorOptions options;
  std::unique_ptr<FallbackScorer> scorer;  // scoring thread only (after create)
  HealthTracker tracker;                   // scoring thread only
  FrameReader reader;                      // staging thread only: projection and input checks
  ScoredFrame scored;                      // scoring thread only: collected into, kept
  MonitorReport report;                    // scoring thread only: the report being made
  const BackendChoice choice;
  std::string startup_warning;  // the fallback at creation, for the first report
  bool fallback_counted = false;

  mutable std::mutex m;
  std::condition_variable staging_cv;  // a frame in the mailbox, or stopping
  std::condition_variable scoring_cv;  // a frame in the staged slot, or stopping
  std::condition_variable reports_cv;  // a report queued
  std::condition_variable idle_cv;     // a stage took or finished a frame (a slot freed)
  // Every job there is, and those not in the pipeline (reserved for all of them): a job is
  // made only when every one is in use.
  std::vector<std::unique_ptr<Job>> jobs;
  std::vector<Job*> free_jobs;
  Job* mailbox = nullptr;  // submitted, not yet taken by the staging thread
  Job* staged = nullptr;   // projected, not yet taken by the scoring thread
  std::vector<PointCloud> spare_clouds;  // projected, for take_spare (once it was called)
  std::vector<RangeImage> spare_images;  // replaced by submitted ones, for take_spare
  bool recycle_clouds = false;           // take_spare(PointCloud&) was called
  bool recycle_images = false;           // take_spare(RangeImage&) was called
  bool staging_busy = false;
  bool scoring_busy = false;
  bool closed = false;
  bool stopping = false;
  uint64_t next_sequence = 0;
  MonitorCounters counters;
  HealthState state = HealthState::unknown;
  Backend backend;
  SlotRing<MonitorReport> reports;  // at most max_queued_reports

  std::thread staging_thread;
  std::thread scoring_thread;

  Impl(MonitorOptions o, std::unique_ptr<FallbackScorer> s)
      : options(std::move(o)),
        scorer(std::move(s)),
        tracker(options.thresholds),
        // One thread: the projection overlaps the scoring, which has the cores (cpu backend).
        reader(options.setup, 1),
        choice(scorer->choice()),
        backend(scorer->backend()) {
    if (auto w = scorer->take_warning()) startup_warning = std::move(*w);
    if (scorer->on_fallback()) {
      counters.fallbacks = 1;
      fallback_counted = true;
    }
    spare_clouds.reserve(kSpares);
    spare_images.reserve(kSpares);
  }

  bool idle() const { return !mailbox && !staged && !staging_busy && !scoring_busy; }

  // A job for a new frame, under the lock: a free one, or a new one when all are in use.
  Job& take_job() {
    if (free_jobs.empty()) {
      jobs.push_back(std::make_unique<Job>());
      free_jobs.reserve(jobs.size());
      return *jobs.back();
    }
    Job* job = free_jobs.back();
    free_jobs.pop_back();
    return *job;
  }

  // Gives a job back, under the lock; a cloud it still holds (a frame dropped unprojected)
  // goes to the spares.
  void release(Job& job) {
    keep_spare(spare_clouds, recycle_clouds, job.cloud);
    free_jobs.push_back(&job);
  }

  // Takes the frame out of a slot for a stage, under the lock. The slot is free now: a blocked
  // submit (or a staging thread waiting for the staged slot) may go on.
  Job& take(Job*& slot, bool& busy) {
    Job& job = *slot;
    slot = nullptr;
    busy = true;
    idle_cv.notify_all();
    return job;
  }

  // Puts a frame into the mailbox: `fill(job)` hands the frame over, under the lock.
  template <class Fill>
  Status accept(double timestamp, Fill fill) {
    const auto submitted = Clock::now();
    std::unique_lock lk(m);
    if (options.backpressure == Backpressure::block)
      idle_cv.wait(lk, [&] { return stopping || closed || !mailbox; });
    if (closed || stopping) return fail(Errc::invalid_argument, "monitor: submit after close");
    Job& job = take_job();
    job.sequence = next_sequence++;
    job.timestamp = timestamp;
    job.submitted = submitted;
    job.projection = std::chrono::nanoseconds{0};
    job.projection_failed = false;
    job.error.reset();
    job.ticket.reset();
    job.scoring = std::chrono::nanoseconds{0};
    job.frame.warnings.clear();
    fill(job);
    ++counters.submitted;
    // The newest frame replaces the one waiting: the staging thread is behind.
    if (mailbox) {
      ++counters.dropped;
      release(*mailbox);
    }
    mailbox = &job;
    staging_cv.notify_one();
    return {};
  }

  // Projects a cloud into the job's image (images were checked at submit).
  void stage(Job& job) {
    if (job.is_cloud) {
      const auto t0 = Clock::now();
      auto ok = reader.image_of(job.cloud, job.frame);
      job.projection = Clock::now() - t0;
      if (!ok) {
        job.error = ok.error();
        job.projection_failed = true;
        return;
      }
    }
    const RangeImage& image = job.frame.image;
    job.geometry = image.geometry;
    job.no_return = no_return_by_sector(image);
  }

  void staging_loop() {
    std::unique_lock lk(m);
    for (;;) {
      staging_cv.wait(lk, [&] { return stopping || mailbox; });
      if (stopping) return;
      Job& job = take(mailbox, staging_busy);
      lk.unlock();
      stage(job);
      lk.lock();
      // Projected: the cloud is the producer's again (take_spare).
      keep_spare(spare_clouds, recycle_clouds, job.cloud);
      if (options.backpressure == Backpressure::block) {
        idle_cv.wait(lk, [&] { return stopping || !staged; });
        if (stopping) return;
      }
      // The scoring thread is behind: the older staged frame gives way to this one.
      if (staged) {
        ++counters.dropped;
        release(*staged);
      }
      staged = &job;
      staging_busy = false;
      scoring_cv.notify_one();
      idle_cv.notify_all();
    }
  }

  // Hands a staged frame to the scorer (on Vulkan: uploads and submits it, and returns while
  // the device computes). A frame that could not be projected has nothing to start. The
  // scorer keeps the image while a fallback is pending, to rescore it there if the device
  // fails meanwhile (the job's image is then made anew for its next frame).
  void start(Job& job) {
    if (job.error) return;
    auto t = timed(job.scoring, [&] {
      return scorer->start(std::move(job.frame.image), options.setup.metric);
    });
    if (t)
      job.ticket = *t;
    else
      job.error = t.error();
  }

  // The report of the oldest started frame into `r`, waiting for its score. Every field is
  // set anew in the strings and vectors `r` has (a report a consumer gave back).
  void finish(Job& job, MonitorReport& r) {
    r.sequence = job.sequence;
    r.timestamp = job.timestamp;
    r.projection = job.projection;
    r.scoring = std::chrono::nanoseconds{0};
    std::swap(r.warnings, job.frame.warnings);  // the job's next frame clears the old ones
    r.status.reset();
    r.score.reset();
    r.backend.reset();
    r.device.clear();
    r.warning.clear();
    r.error.reset();
    r.verdict.reset();
    r.trouble.clear();
    FrameEvidence evidence{FrameEvidence::Kind::failed, 0.0};
    if (!job.ticket) {
      // A cloud that could not be projected, or (not expected: the loop keeps within
      // max_in_flight) a frame the scorer would not start.
      r.error = job.error;
      r.warning = std::string(job.projection_failed ? "frame could not be projected: "
                                                    : "frame could not be started: ") +
                  job.error->message;
    } else {
      ScoredFrame& c = scored;
      timed(job.scoring, [&] { scorer->collect_frame_into(*job.ticket, c); });
      r.scoring = job.scoring;
      if (c.score.ok()) {
        r.backend = c.backend;
        r.device = c.device;
      }
      r.warning = c.warning;
      evidence = evidence_of(c.score);
      if (c.score.ok()) {
        r.status = c.score->status;
        r.score = c.score->score;
        if (!c.score->n.empty())
          trouble_phrase_into(trouble_map(*c.score, job.geometry, options.setup.metric, job.no_return),
                              r.trouble);
      } else {
        r.error = c.score.error();
        if (r.warning.empty()) r.warning = "frame could not be scored: " + c.score.error().message;
      }
      if (scorer->on_fallback() && !fallback_counted) {
        fallback_counted = true;
        std::lock_guard lk(m);
        ++counters.fallbacks;
      }
    }
    if (!startup_warning.empty()) {
      r.warning = r.warning.empty() ? startup_warning : startup_warning + "; " + r.warning;
      startup_warning.clear();
    }
    if (options.verdicts)
      r.verdict = r.status ? verdict(*options.verdicts, *r.status, r.score) : judge_failure(*options.verdicts);
    r.previous = tracker.state();
    r.state = tracker.update(evidence);
    r.state_changed = r.state != r.previous;
  }

  // Queues the finished report for poll(), under the lock: swapped into the ring's next slot,
  // whose old contents (a report a consumer swapped its own for) are filled next.
  void queue(MonitorReport& r) {
    if (reports.size() >= options.max_queued_reports) {
      reports.pop();
      ++counters.reports_dropped;
    }
    std::swap(reports.push(), r);
    reports_cv.notify_one();
  }

  // Double buffering: after starting frame k, a frame already staged is started too (its
  // upload overlaps k's compute on the device) before k is collected. A frame is never held
  // back waiting for a successor, so at 10-20 Hz, when k is done long before k+1 arrives,
  // nothing overlaps and latency is one frame's; when frames queue up, two are in flight.
  void scoring_loop() {
    SlotRing<Job*> in_flight;  // started, in order
    std::unique_lock lk(m);
    for (;;) {
      if (in_flight.empty()) {
        scoring_cv.wait(lk, [&] { return stopping || staged; });
        if (stopping) return;
      }
      // Ahead only where the device computes meanwhile (max_in_flight() > 1): on a host
      // backend start() is the whole scoring, and would delay the report of the frame before
      // it. Frames that failed projection count too, though they take no device slot.
      while (staged && !stopping &&
             in_flight.size() < static_cast<std::size_t>(std::max(1, scorer->max_in_flight()))) {
        Job& job = take(staged, scoring_busy);
        in_flight.push() = &job;
        lk.unlock();
        start(job);
        lk.lock();
      }
      lk.unlock();
      Job& job = *in_flight.front();
      MonitorReport& r = report;
      finish(job, r);
      lk.lock();
      in_flight.pop();
      ++counters.scored;
      if (r.state == HealthState::fault) ++counters.failed;
      state = r.state;
      backend = scorer->backend();
      r.latency = Clock::now() - job.submitted;
      r.counters = counters;
      release(job);
      if (options.on_report) {
        lk.unlock();
        options.on_report(r);
        lk.lock();
      } else {
        queue(r);
      }
      scoring_busy = !in_flight.empty();
      idle_cv.notify_all();
    }
  }

  // Takes the oldest report into `out`, under the lock; false when none waits.
  bool pop_report_into(MonitorReport& out) {
    if (reports.empty()) return false;
    std::swap(out, reports.front());
    reports.pop();
    return true;
  }
};

Result<std::unique_ptr<Monitor>> Monitor::create(MonitorOptions options) {
  LIDARQ_TRY(validate(options.thresholds));
  const FrameSetup& setup = options.setup;
  LIDARQ_TRY(validate(setup.geometry));
  LIDARQ_TRY(check_grid(setup));
  if (setup.rings) LIDARQ_TRY(validate(*setup.rings, setup.geometry));
  if (options.max_queued_reports < 1)
    return fail(Errc::invalid_argument, "monitor: max_queued_reports must be >= 1");
  FallbackOptions fo;
  fo.fallback = options.fallback_backend;
  fo.scorer = options.scorer;
  fo.factory = options.scorer_factory;
  auto scorer = FallbackScorer::create(options.backend, std::move(fo));
  if (!scorer) return scorer.error().with_context("monitor");
  auto impl = std::make_unique<Impl>(std::move(options), std::move(scorer).value());
  Impl* p = impl.get();
  p->staging_thread = std::thread([p] { p->staging_loop(); });
  p->scoring_thread = std::thread([p] { p->scoring_loop(); });
  return std::unique_ptr<Monitor>(new Monitor(std::move(impl)));
}

Monitor::Monitor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Monitor::~Monitor() {
  {
    std::lock_guard lk(impl_->m);
    impl_->stopping = true;
  }
  impl_->staging_cv.notify_all();
  impl_->scoring_cv.notify_all();
  impl_->idle_cv.notify_all();
  impl_->staging_thread.join();
  impl_->scoring_thread.join();
}

Status Monitor::submit(PointCloud cloud, double timestamp) {
  return impl_->accept(timestamp, [&](Job& job) {
    job.is_cloud = true;
    std::swap(job.cloud, cloud);  // the job's is empty: projected clouds leave it
  });
}

Status Monitor::submit(RangeImage image, double timestamp) {
  // Checked here, on the caller's thread, so a malformed image is the caller's error and not a
  // fault of the sensor.
  LIDARQ_TRY(check_image(image, impl_->options.setup.metric));
  Impl& p = *impl_;
  return p.accept(timestamp, [&](Job& job) {
    job.is_cloud = false;
    std::swap(job.frame.image, image);
    // The job's image of an earlier frame: for take_spare.
    keep_spare(p.spare_images, p.recycle_images, image);
  });
}

bool Monitor::take_spare(PointCloud& cloud) {
  std::lock_guard lk(impl_->m);
  impl_->recycle_clouds = true;
  if (!take_from(impl_->spare_clouds, cloud)) return false;
  cloud.clear();
  return true;
}

bool Monitor::take_spare(RangeImage& image) {
  std::lock_guard lk(impl_->m);
  impl_->recycle_images = true;
  return take_from(impl_->spare_images, image);
}

std::optional<MonitorReport> Monitor::poll() {
  std::lock_guard lk(impl_->m);
  if (impl_->reports.empty()) return std::nullopt;
  MonitorReport r = std::move(impl_->reports.front());
  impl_->reports.pop();
  return r;
}

std::optional<MonitorReport> Monitor::wait_for(std::chrono::nanoseconds timeout) {
  std::unique_lock lk(impl_->m);
  if (!impl_->reports_cv.wait_for(lk, timeout, [&] { return !impl_->reports.empty(); }))
    return std::nullopt;
  MonitorReport r = std::move(impl_->reports.front());
  impl_->reports.pop();
  return r;
}

bool Monitor::poll_into(MonitorReport& out) {
  std::lock_guard lk(impl_->m);
  return impl_->pop_report_into(out);
}

bool Monitor::wait_for_into(MonitorReport& out, std::chrono::nanoseconds timeout) {
  std::unique_lock lk(impl_->m);
  if (!impl_->reports_cv.wait_for(lk, timeout, [&] { return !impl_->reports.empty(); }))
    return false;
  return impl_->pop_report_into(out);
}

void Monitor::close() {
  std::unique_lock lk(impl_->m);
  impl_->closed = true;
  impl_->idle_cv.wait(lk, [&] { return impl_->idle(); });
}

MonitorCounters Monitor::counters() const {
  std::lock_guard lk(impl_->m);
  return impl_->counters;
}

HealthState Monitor::state() const {
  std::lock_guard lk(impl_->m);
  return impl_->state;
}

Backend Monitor::backend() const {
  std::lock_guard lk(impl_->m);
  return impl_->backend;
}

BackendChoice Monitor::backend_choice() const { return impl_->choice; }

}  // namespace lidarq
