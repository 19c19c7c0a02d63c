// The online monitor: a one-frame mailbox, a staging thread (projection), a one-frame staged
// slot and a scoring thread with up to two frames in flight on the device (README.md says
// what overlaps and what is dropped when).

#include "lidarq/monitor.hpp"

#include <algorithm>
#include <array>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <variant>

#include "core/image_checks.hpp"
#include "lidarq/fallback_scorer.hpp"
#include "lidarq/trouble_map.hpp"

namespace lidarq {

namespace {

using Clock = std::chrono::steady_clock;

// A frame on its way through the pipeline.
struct Job {
  uint64_t sequence = 0;
  double timestamp = 0.0;
  Clock::time_point submitted;
  std::variant<PointCloud, RangeImage> frame;
  std::chrono::nanoseconds projection{0};
  std::optional<Error> error;  // staging or start failed: the frame is reported as fault
  std::optional<Ticket> ticket;          // started on the scorer
  std::chrono::nanoseconds scoring{0};   // time inside the scorer's calls so far
  std::vector<FrameWarning> warnings;    // the input checks' findings
  ImageGeometry geometry;                // of the image scored, for the trouble map
  std::array<double, kSectors> no_return{};  // measured before the image goes to the scorer
};

// Runs one scorer call, adding its time to `elapsed`.
template <class Call>
auto timed(std::chrono::nanoseconds& elapsed, Call call) {
  const auto t0 = Clock::now();
  auto r = call();
  elapsed += Clock::now() - t0;
  return r;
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

}  // namespace

struct Monitor::Impl {
  MonitorOptions options;
  std::unique_ptr<FallbackScorer> scorer;  // scoring thread only (after create)
  HealthTracker tracker;                   // scoring thread only
  const BackendChoice choice;
  std::string startup_warning;  // the fallback at creation, for the first report
  bool fallback_counted = false;

  mutable std::mutex m;
  std::condition_variable staging_cv;  // a frame in the mailbox, or stopping
  std::condition_variable scoring_cv;  // a frame in the staged slot, or stopping
  std::condition_variable reports_cv;  // a report queued
  std::condition_variable idle_cv;     // a stage took or finished a frame (a slot freed)
  std::optional<Job> mailbox;          // submitted, not yet taken by the staging thread
  std::optional<Job> staged;           // projected, not yet taken by the scoring thread
  bool staging_busy = false;
  bool scoring_busy = false;
  bool closed = false;
  bool stopping = false;
  uint64_t next_sequence = 0;
  MonitorCounters counters;
  HealthState state = HealthState::unknown;
  Backend backend;
  std::deque<MonitorReport> reports;

  std::thread staging_thread;
  std::thread scoring_thread;

  Impl(MonitorOptions o, std::unique_ptr<FallbackScorer> s)
      : options(std::move(o)),
        scorer(std::move(s)),
        tracker(options.thresholds),
        choice(scorer->choice()),
        backend(scorer->backend()) {
    if (auto w = scorer->take_warning()) startup_warning = std::move(*w);
    if (scorer->on_fallback()) {
      counters.fallbacks = 1;
      fallback_counted = true;
    }
  }

  bool idle() const { return !mailbox && !staged && !staging_busy && !scoring_busy; }

  // Takes the frame out of a slot for a stage, under the lock. The slot is free now: a blocked
  // submit (or a staging thread waiting for the staged slot) may go on.
  Job take(std::optional<Job>& slot, bool& busy) {
    Job job = std::move(*slot);
    slot.reset();
    busy = true;
    idle_cv.notify_all();
    return job;
  }

  Status accept(std::variant<PointCloud, RangeImage> frame, double timestamp) {
    Job job;
    job.timestamp = timestamp;
    job.submitted = Clock::now();
    job.frame = std::move(frame);
    std::unique_lock lk(m);
    if (options.backpressure == Backpressure::block)
      idle_cv.wait(lk, [&] { return stopping || closed || !mailbox; });
    if (closed || stopping) return fail(Errc::invalid_argument, "monitor: submit after close");
    job.sequence = next_sequence++;
    ++counters.submitted;
    // The newest frame replaces the one waiting: the staging thread is behind.
    if (mailbox) ++counters.dropped;
    mailbox = std::move(job);
    staging_cv.notify_one();
    return {};
  }

  // Projects a cloud; images were checked at submit.
  void stage(Job& job) const {
    auto* cloud = std::get_if<PointCloud>(&job.frame);
    if (cloud) {
      const auto t0 = Clock::now();
      auto image = frame_image(*cloud, options.setup);
      job.projection = Clock::now() - t0;
      if (!image) {
        job.error = image.error();
        return;
      }
      job.warnings = std::move(image->warnings);
      job.frame = std::move(image->image);
    }
    const RangeImage& image = std::get<RangeImage>(job.frame);
    job.geometry = image.geometry;
    job.no_return = no_return_by_sector(image);
  }

  void staging_loop() {
    std::unique_lock lk(m);
    for (;;) {
      staging_cv.wait(lk, [&] { return stopping || mailbox; });
      if (stopping) return;
      Job job = take(mailbox, staging_busy);
      lk.unlock();
      stage(job);
      lk.lock();
      if (options.backpressure == Backpressure::block) {
        idle_cv.wait(lk, [&] { return stopping || !staged; });
        if (stopping) return;
      }
      // The scoring thread is behind: the older staged frame gives way to this one.
      if (staged) ++counters.dropped;
      staged = std::move(job);
      staging_busy = false;
      scoring_cv.notify_one();
      idle_cv.notify_all();
    }
  }

  // Hands a staged frame to the scorer (on Vulkan: uploads and submits it, and returns while
  // the device computes). A frame that could not be projected has nothing to start. The
  // scorer keeps the image while a fallback is pending, to rescore it there if the device
  // fails meanwhile.
  void start(Job& job) {
    if (job.error) return;
    auto t = timed(job.scoring, [&] {
      return scorer->start(std::move(std::get<RangeImage>(job.frame)), options.setup.metric);
    });
    if (t)
      job.ticket = *t;
    else
      job.error = t.error();
  }

  // The report of the oldest started frame, waiting for its score.
  MonitorReport finish(Job& job) {
    MonitorReport r;
    r.sequence = job.sequence;
    r.timestamp = job.timestamp;
    r.projection = job.projection;
    r.warnings = std::move(job.warnings);
    FrameEvidence evidence{FrameEvidence::Kind::failed, 0.0};
    if (!job.ticket) {
      // A cloud that could not be projected, or (not expected: the loop keeps within
      // max_in_flight) a frame the scorer would not start.
      r.error = job.error;
      r.warning = std::string(std::holds_alternative<PointCloud>(job.frame)
                                  ? "frame could not be projected: "
                                  : "frame could not be started: ") +
                  job.error->message;
    } else {
      ScoredFrame c = timed(job.scoring, [&] { return scorer->collect_frame(*job.ticket); });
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
          r.trouble = trouble_phrase(
              trouble_map(*c.score, job.geometry, options.setup.metric, job.no_return));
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
    return r;
  }

  // Double buffering: after starting frame k, a frame already staged is started too (its
  // upload overlaps k's compute on the device) before k is collected. A frame is never held
  // back waiting for a successor, so at 10-20 Hz, when k is done long before k+1 arrives,
  // nothing overlaps and latency is one frame's; when frames queue up, two are in flight.
  void scoring_loop() {
    std::deque<Job> in_flight;  // started, in order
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
        in_flight.push_back(take(staged, scoring_busy));
        lk.unlock();
        start(in_flight.back());
        lk.lock();
      }
      lk.unlock();
      MonitorReport r = finish(in_flight.front());
      lk.lock();
      const Job job = std::move(in_flight.front());
      in_flight.pop_front();
      ++counters.scored;
      if (r.state == HealthState::fault) ++counters.failed;
      state = r.state;
      backend = scorer->backend();
      r.latency = Clock::now() - job.submitted;
      r.counters = counters;
      if (options.on_report) {
        lk.unlock();
        options.on_report(r);
        lk.lock();
      } else {
        if (reports.size() >= options.max_queued_reports) {
          reports.pop_front();
          ++counters.reports_dropped;
        }
        reports.push_back(std::move(r));
        reports_cv.notify_one();
      }
      scoring_busy = !in_flight.empty();
      idle_cv.notify_all();
    }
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
  return impl_->accept(std::move(cloud), timestamp);
}

Status Monitor::submit(RangeImage image, double timestamp) {
  // Checked here, on the caller's thread, so a malformed image is the caller's error and not a
  // fault of the sensor.
  LIDARQ_TRY(check_image(image, impl_->options.setup.metric));
  return impl_->accept(std::move(image), timestamp);
}

std::optional<MonitorReport> Monitor::poll() {
  std::lock_guard lk(impl_->m);
  if (impl_->reports.empty()) return std::nullopt;
  MonitorReport r = std::move(impl_->reports.front());
  impl_->reports.pop_front();
  return r;
}

std::optional<MonitorReport> Monitor::wait_for(std::chrono::nanoseconds timeout) {
  std::unique_lock lk(impl_->m);
  if (!impl_->reports_cv.wait_for(lk, timeout, [&] { return !impl_->reports.empty(); }))
    return std::nullopt;
  MonitorReport r = std::move(impl_->reports.front());
  impl_->reports.pop_front();
  return r;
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
