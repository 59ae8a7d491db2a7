#include "connections.hpp"

#include <dlfcn.h>
#include <sys/epoll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <utility>

#include "tcp_bytes.hpp"

// Last: <httplib.h> pulls in <resolv.h>.
#include <httplib.h>

namespace hetuav::server {
namespace {

using Clock = std::chrono::steady_clock;

enum Phase : std::uint64_t { kFree, kWaiting, kHeaders, kBody, kHandling, kIdle, kExpired };

// A slot's phase (low 4 bits) and the deadline that goes with it (steady-clock ticks, the other
// bits) in one word, so that every change of the two is one compare-and-swap.
constexpr std::uint64_t pack(std::uint64_t phase, std::int64_t deadline) {
  return (static_cast<std::uint64_t>(deadline) << 4) | phase;
}
constexpr std::uint64_t phase_of(std::uint64_t state) { return state & 15u; }
constexpr std::int64_t deadline_of(std::uint64_t state) {
  return static_cast<std::int64_t>(state >> 4);
}

std::int64_t ticks(Clock::time_point t) { return t.time_since_epoch().count(); }

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("server config: " + what);
}

// The socket the calling thread's last accept() returned. httplib's listen loop accepts and
// then enqueues the connection's task on the same thread, so the queue reads it there.
thread_local int t_accepted = -1;
// The connection the calling thread serves (a pool's Slot), while it serves one.
thread_local void* t_slot = nullptr;

// A waiting connection is peeked at most this many times and this far: peeking re-reads the
// socket's queue from its start (its cost grows with the segments queued), so a client that
// dribbles is handed to a thread, whose reads consume, after a few arrivals.
constexpr std::size_t kPeekBytes = 2048;
constexpr int kPeeks = 8;

}  // namespace

void ConnectionLimits::validate() const {
  require(min_threads >= 1 && min_threads <= 4096, "http_threads must be in [1, 4096]");
  require(max_connections >= 1 && max_connections <= 65536,
          "max_connections must be in [1, 65536]");
  require(min_threads <= max_connections, "http_threads must not exceed max_connections");
  require(health_reserve >= 0 && health_reserve <= 1024, "health_reserve must be in [0, 1024]");
  require(header_timeout_s > 0.0 && header_timeout_s <= 3600.0,
          "header_timeout_s must be in (0, 3600]");
  require(reserve_header_timeout_s > 0.0 && reserve_header_timeout_s <= header_timeout_s,
          "the reserve's header timeout must be in (0, header_timeout_s]");
  require(body_timeout_s > 0.0 && body_timeout_s <= 3600.0, "body_timeout_s must be in (0, 3600]");
  require(min_body_rate >= 1.0, "min_body_rate must be at least 1 byte/s");
  require(max_header_bytes >= 1024, "max_header_bytes must be at least 1024");
  require(idle_thread_s > 0.0, "idle_thread_s must be positive");
  require(tick_s > 0.0 && tick_s <= 1.0, "tick_s must be in (0, 1]");
  require(evict_after_s >= 0.0, "evict_after_s must not be negative");
}

struct ConnectionPool::Slot {
  std::atomic<std::uint64_t> state{pack(kFree, 0)};  ///< phase and deadline (pack)
  std::atomic<std::int64_t> since{0};         ///< accepted (kWaiting) or idle since (kIdle), ticks
  std::atomic<std::int64_t> idle_bytes{0};    ///< bytes received when it went idle
  std::atomic<std::int64_t> header_bytes{0};  ///< read by httplib since its request began
  int sock = -1;             ///< the descriptor, for its own thread (fd may be cleared under it)
  int fd = -1;               ///< guarded by the pool's mutex; -1 once closed
  std::uint32_t gen = 0;     ///< guarded; changes at every release (stale epoll events)
  int peeks = 0;             ///< guarded; peeks while waiting
  bool partial = false;      ///< handed to a thread before its headers were complete
  std::function<void()> fn;  ///< httplib's task while kWaiting (guarded)
  bool reserve = false;      ///< set before the job is queued
  ConnectionPool* pool = nullptr;

  std::uint64_t phase() const { return phase_of(state.load()); }
  /// A worker's move to `to` (never out of kExpired: the watchdog already cut the socket).
  void enter(std::uint64_t to, std::int64_t until = 0) {
    std::uint64_t cur = state.load();
    while (phase_of(cur) != kExpired && !state.compare_exchange_weak(cur, pack(to, until))) {
    }
  }
  /// Marks the connection cut if it is in phase `from` (as `seen`); true if this call did.
  bool cut(std::uint64_t seen) { return state.compare_exchange_strong(seen, pack(kExpired, 0)); }
};

}  // namespace hetuav::server

// Interposes the C library's accept(), recv() and close() for the whole process (httplib's
// shared library calls them through the PLT; a program's own definitions win). Each call is
// the C library's own (accept4 without flags, recvfrom without an address, the close system
// call); the pool only watches: which socket was accepted, how many header bytes httplib has
// read (it buffers a header line without bound), and when a served socket is closed (so that
// its number, free for reuse, is no longer the pool's to shut).
extern "C" int accept(int fd, sockaddr* __restrict addr, socklen_t* __restrict len) {
  const int s = ::accept4(fd, addr, len, 0);
  hetuav::server::t_accepted = s;
  return s;
}

extern "C" ssize_t recv(int fd, void* buf, size_t n, int flags) {
  const ssize_t r = ::recvfrom(fd, buf, n, flags, nullptr, nullptr);
  if (r > 0 && hetuav::server::t_slot && !(flags & MSG_PEEK) &&
      !hetuav::server::ConnectionPool::read_by_thread(hetuav::server::t_slot, fd, r))
    return 0;  // over the header budget: the connection reads as closed
  return r;
}

extern "C" int close(int fd) {
  if (hetuav::server::t_slot)
    hetuav::server::ConnectionPool::closed_by_thread(hetuav::server::t_slot, fd);
  return static_cast<int>(::syscall(SYS_close, fd));
}

namespace hetuav::server {

// The queue httplib owns for one listen loop; it forwards to the pool, which outlives it.
class ConnectionPool::Queue : public httplib::TaskQueue {
 public:
  explicit Queue(ConnectionPool& pool) : pool_(pool) {}
  void enqueue(std::function<void()> fn) override { pool_.enqueue(std::move(fn)); }
  void shutdown() override { pool_.drain(); }

 private:
  ConnectionPool& pool_;
};

namespace {
// Places beyond the limit and the reserve for newcomers that evicted a connection served by a
// thread (whose place frees only when its thread has ended it).
int spare_places(const ConnectionLimits& l) { return std::min(l.max_connections, 64); }
}  // namespace

ConnectionPool::ConnectionPool(ConnectionLimits limits)
    : limits_(std::move(limits)),
      n_slots_(limits_.max_connections + limits_.health_reserve + spare_places(limits_)) {
  limits_.validate();
  slots_.reset(new Slot[static_cast<std::size_t>(n_slots_)]);
  epoll_fd_ = ::epoll_create1(EPOLL_CLOEXEC);
  if (epoll_fd_ < 0) throw std::system_error(errno, std::generic_category(), "epoll_create1");
  free_.reserve(static_cast<std::size_t>(n_slots_));
  for (int i = n_slots_ - 1; i >= 0; --i) {
    slots_[i].pool = this;
    free_.push_back(i);
  }
  watchdog_ = std::thread([this] { watchdog(); });
}

ConnectionPool::~ConnectionPool() {
  {
    std::unique_lock lock(mu_);
    stopping_ = true;
    work_cv_.notify_all();
  }
  watchdog_.join();
  std::unique_lock lock(mu_);
  for (int i = 0; i < n_slots_; ++i)
    if (slots_[i].phase() == kWaiting) close_waiting(i, "");
  for (const auto& l : lingering_) ::close(l.fd);
  lingering_.clear();
  done_cv_.wait(lock, [&] { return threads_ == 0; });
  ::close(epoll_fd_);
}

httplib::TaskQueue* ConnectionPool::new_task_queue() { return new Queue(*this); }

bool ConnectionPool::accept_hook_active() {
  return dlsym(RTLD_DEFAULT, "accept") == reinterpret_cast<void*>(&::accept) &&
         dlsym(RTLD_DEFAULT, "recv") == reinterpret_cast<void*>(&::recv) &&
         dlsym(RTLD_DEFAULT, "close") == reinterpret_cast<void*>(&::close);
}

ConnectionPool::Stats ConnectionPool::stats() const {
  Stats s;
  s.open = open_;
  s.waiting = waiting_;
  s.reserve_open = reserve_open_;
  s.threads = threads_;
  s.accepted = accepted_;
  s.refused = refused_;
  s.evicted = evicted_;
  s.header_timeouts = header_timeouts_;
  s.body_timeouts = body_timeouts_;
  s.headers_too_large = headers_too_large_;
  return s;
}

void ConnectionPool::enqueue(std::function<void()> fn) {
  const int fd = std::exchange(t_accepted, -1);
  ++accepted_;
  std::unique_lock lock(mu_);
  if (fd < 0) {  // not from an accept() seen here: served untracked
    jobs_.push_back({std::move(fn), -1});
    dispatch(-1);
    return;
  }
  // A descriptor is reused only after its close: whoever held it must no longer be shut.
  if (static_cast<std::size_t>(fd) >= slot_of_fd_.size())
    slot_of_fd_.resize(static_cast<std::size_t>(fd) * 2 + 64, -1);
  if (slot_of_fd_[fd] >= 0) slots_[slot_of_fd_[fd]].fd = -1;
  slot_of_fd_[fd] = -1;
  const auto now = Clock::now();
  bool reserve = false;
  if (!stopping_ && open_ - reserve_open_ >= limits_.max_connections)
    reserve = make_room(now) != Room::kServed;  // a reserve connection's place is a reserve place
  if (stopping_ || free_.empty() || (reserve && reserve_open_ >= limits_.health_reserve)) {
    lock.unlock();
    refuse(fd);  // the closure only names the socket: dropping it leaks nothing
    return;
  }
  const int slot = free_.back();
  free_.pop_back();
  slot_of_fd_[fd] = slot;
  Slot& s = slots_[slot];
  s.fd = fd;
  s.sock = fd;
  s.fn = std::move(fn);
  s.reserve = reserve;
  s.peeks = 0;
  s.partial = false;
  s.header_bytes = 0;
  s.idle_bytes = 0;
  const double t = reserve ? limits_.reserve_header_timeout_s : limits_.header_timeout_s;
  s.since = ticks(now);
  s.state = pack(kWaiting, ticks(now + seconds(t)));
  ++open_;
  ++waiting_;
  if (reserve) ++reserve_open_;
  // Edge-triggered: the watchdog only peeks, so the socket stays readable; each arrival is one
  // event (and data already there when it is added is one too).
  epoll_event ev{};
  ev.events = EPOLLIN | EPOLLRDHUP | EPOLLET;
  ev.data.u64 = (static_cast<std::uint64_t>(s.gen) << 32) | static_cast<std::uint32_t>(slot);
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &ev) != 0) dispatch(slot);
}

// At the limit a newcomer takes the place of the connection that has waited longest for its
// headers, or else of the longest-idle keep-alive connection (or one handed over with its
// headers incomplete: a TLS handshake, a dribbler), once either has waited evict_after_s: a
// client that sends its request at once is never the one closed, and stalled or idle
// connections cannot hold the limit against new ones. mu_ held.
ConnectionPool::Room ConnectionPool::make_room(Clock::time_point now) {
  const std::int64_t cutoff = ticks(now - seconds(limits_.evict_after_s));
  int waiting = -1, served = -1;
  for (int i = 0; i < n_slots_; ++i) {
    const Slot& s = slots_[i];
    if (s.fd < 0) continue;
    const std::uint64_t p = s.phase();
    if (s.since.load() > cutoff) continue;
    if (p == kWaiting) {
      if (waiting < 0 || s.since < slots_[waiting].since) waiting = i;
    } else if (p == kIdle || (p == kHeaders && s.partial)) {
      if (served < 0 || s.since < slots_[served].since) served = i;
    }
  }
  if (waiting >= 0) {
    ++evicted_;
    const bool reserve = slots_[waiting].reserve;
    close_waiting(waiting, limits_.refusal);
    return reserve ? Room::kReserve : Room::kServed;
  }
  // A served connection's place frees when its thread has ended it: the newcomer takes a spare
  // one. An idle connection that has just sent its next request keeps its place.
  if (served < 0 || free_.empty()) return Room::kNone;
  Slot& v = slots_[served];
  const std::uint64_t seen = v.state.load();
  if (phase_of(seen) == kIdle && tcp_bytes_received(v.fd) > v.idle_bytes.load()) return Room::kNone;
  if ((phase_of(seen) != kIdle && phase_of(seen) != kHeaders) || !v.cut(seen)) return Room::kNone;
  ::shutdown(v.fd, SHUT_RDWR);
  ++evicted_;
  return v.reserve ? Room::kReserve : Room::kServed;
}

// Hands a connection to a thread (slot < 0: its job is already queued). mu_ held.
void ConnectionPool::dispatch(int slot) {
  if (slot >= 0) {
    Slot& s = slots_[slot];
    ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, s.fd, nullptr);
    s.header_bytes = 0;
    s.enter(kHeaders, deadline_of(s.state.load()));  // the header deadline goes on
    --waiting_;
    jobs_.push_back({std::move(s.fn), slot});
    s.fn = nullptr;
  }
  if (static_cast<std::size_t>(idle_) >= jobs_.size()) {
    work_cv_.notify_one();
    return;
  }
  try {
    std::thread([this] { worker(); }).detach();
    ++threads_;
  } catch (const std::system_error&) {
    if (threads_ > 0) return;  // the job waits for a thread that ends its connection
    Job job = std::move(jobs_.back());
    jobs_.pop_back();
    if (job.slot < 0) return;
    const int fd = slots_[job.slot].fd;
    release(job.slot);
    linger(fd, limits_.refusal);
  }
}

void ConnectionPool::drain() {
  std::unique_lock lock(mu_);
  // The listener is closed: a connection that has not sent its request gets none served.
  for (int i = 0; i < n_slots_; ++i)
    if (slots_[i].phase() == kWaiting) close_waiting(i, "");
  done_cv_.wait(lock, [&] { return open_ == 0 && jobs_.empty(); });
}

void ConnectionPool::worker() {
  std::unique_lock lock(mu_);
  for (;;) {
    ++idle_;
    const bool woken = work_cv_.wait_for(lock, seconds(limits_.idle_thread_s),
                                         [&] { return !jobs_.empty() || stopping_; });
    --idle_;
    if (jobs_.empty()) {
      if (stopping_ || (!woken && threads_ > limits_.min_threads)) break;
      continue;
    }
    Job job = std::move(jobs_.front());
    jobs_.pop_front();
    lock.unlock();
    t_slot = job.slot >= 0 ? &slots_[job.slot] : nullptr;
    try {
      job.fn();  // httplib's connection loop: serves its requests, then closes the socket
    } catch (...) {
    }
    t_slot = nullptr;
    job.fn = nullptr;
    lock.lock();
    release(job.slot);
  }
  --threads_;
  done_cv_.notify_all();
}

void ConnectionPool::closed_by_thread(void* slot, int fd) {
  auto& s = *static_cast<Slot*>(slot);
  if (fd != s.sock) return;
  std::lock_guard lock(s.pool->mu_);
  if (s.fd >= 0 && static_cast<std::size_t>(s.fd) < s.pool->slot_of_fd_.size())
    s.pool->slot_of_fd_[s.fd] = -1;
  s.fd = -1;
}

void ConnectionPool::release(int slot) {
  if (slot < 0) return;
  Slot& s = slots_[slot];
  if (s.fd >= 0 && slot_of_fd_[s.fd] == slot) slot_of_fd_[s.fd] = -1;
  s.fd = -1;
  s.sock = -1;
  ++s.gen;
  s.state = pack(kFree, 0);
  --open_;
  if (s.reserve) --reserve_open_;
  s.reserve = false;
  free_.push_back(slot);
  done_cv_.notify_all();
}

// Closes a connection that never reached a thread (its descriptor is the pool's). mu_ held.
void ConnectionPool::close_waiting(int slot, const std::string& last_words) {
  Slot& s = slots_[slot];
  const int fd = s.fd;
  ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, fd, nullptr);
  s.fn = nullptr;
  --waiting_;
  release(slot);
  linger(fd, last_words);
}

void ConnectionPool::refuse(int fd) {
  ++refused_;
  std::lock_guard lock(mu_);
  linger(fd, limits_.refusal);
}

// Answers `last_words` and closes, reading what the client sends for up to a second first:
// closing a socket with unread data resets the connection, and the reset can discard the
// answer before the client reads it. mu_ held.
void ConnectionPool::linger(int fd, const std::string& last_words) {
  char buf[4096];
  for (int i = 0; i < 16 && ::recvfrom(fd, buf, sizeof buf, MSG_DONTWAIT, nullptr, nullptr) > 0;
       ++i) {
  }
  if (!last_words.empty()) [[maybe_unused]]
    const auto n = ::send(fd, last_words.data(), last_words.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
  ::shutdown(fd, SHUT_WR);
  if (!stopping_ && lingering_.size() < 4096) {
    lingering_.push_back({fd, Clock::now() + std::chrono::seconds(1)});
    return;
  }
  ::close(fd);
}

void ConnectionPool::watchdog() {
  std::vector<epoll_event> events(256);
  auto last_scan = Clock::now();
  const auto tick = seconds(limits_.tick_s);
  const int tick_ms = std::max(1, static_cast<int>(std::lround(limits_.tick_s * 1e3)));
  for (;;) {
    const int n = ::epoll_wait(epoll_fd_, events.data(), static_cast<int>(events.size()), tick_ms);
    std::unique_lock lock(mu_);
    if (stopping_) return;
    for (int i = 0; i < n; ++i) {
      const auto slot = static_cast<int>(events[i].data.u64 & 0xffffffffu);
      const auto gen = static_cast<std::uint32_t>(events[i].data.u64 >> 32);
      if (slots_[slot].gen == gen)  // else an event of the slot's previous connection
        check_waiting(slot, (events[i].events & EPOLLRDHUP) != 0);
    }
    const auto now = Clock::now();
    if (now - last_scan < tick) continue;
    last_scan = now;
    expire_due(now);
    start_idle_requests(now);
    close_lingering(now);
  }
}

// A waiting connection became readable: hand it over once its headers are complete (a TLS one
// at its first byte: the handshake; a dribbler after a few peeks), close it if the client went
// away (`peer_done`: it sent all it will send). mu_ held, so a peek is short: at most
// kPeekBytes, at most kPeeks times.
void ConnectionPool::check_waiting(int slot, bool peer_done) {
  Slot& s = slots_[slot];
  if (s.phase() != kWaiting) return;
  if (limits_.tls) {
    s.partial = true;
    dispatch(slot);
    return;
  }
  int queued = 0;
  if (::ioctl(s.fd, FIONREAD, &queued) != 0) queued = 0;
  char peek[kPeekBytes];
  const ssize_t n = ::recvfrom(s.fd, peek, std::min<std::size_t>(kPeekBytes, std::max(queued, 1)),
                               MSG_PEEK | MSG_DONTWAIT, nullptr, nullptr);
  if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
    close_waiting(slot, "");
    return;
  }
  if (n < 0) return;
  const std::string_view got(peek, static_cast<std::size_t>(n));
  if (got.find("\r\n\r\n") != std::string_view::npos ||
      got.find("\n\n") != std::string_view::npos) {
    dispatch(slot);
  } else if (peer_done) {
    close_waiting(slot, "");  // its headers can no longer complete
  } else if (++s.peeks >= kPeeks || got.size() == kPeekBytes) {
    s.partial = true;  // a dribbler or long headers: a thread reads on (within the budget)
    dispatch(slot);
  }
}

// Shuts (never closes: a served descriptor belongs to its thread) every connection past its
// header or body deadline; closes a waiting one with 408. The blocked read of a served one
// returns at once and httplib ends the connection.
void ConnectionPool::expire_due(Clock::time_point now) {
  const std::int64_t t = ticks(now);
  for (int i = 0; i < n_slots_; ++i) {
    Slot& s = slots_[i];
    if (s.fd < 0) continue;
    const std::uint64_t seen = s.state.load();
    const std::uint64_t p = phase_of(seen);
    if ((p != kWaiting && p != kHeaders && p != kBody) || deadline_of(seen) > t) continue;
    if (p == kWaiting) {
      ++header_timeouts_;
      close_waiting(i, limits_.header_timeout);
      continue;
    }
    if (!s.cut(seen)) continue;
    // Its thread is reading (headers or body), not writing: the 408 cannot interleave.
    if (p == kHeaders && !limits_.header_timeout.empty()) [[maybe_unused]]
      const auto n = ::send(s.fd, limits_.header_timeout.data(), limits_.header_timeout.size(),
                            MSG_DONTWAIT | MSG_NOSIGNAL);
    ::shutdown(s.fd, SHUT_RDWR);
    ++(p == kHeaders ? header_timeouts_ : body_timeouts_);
  }
}

// A keep-alive connection's next request starts its header deadline with its first byte:
// the socket has received more than when the connection went idle. (Its readability would not
// tell: httplib reads the first bytes as soon as they arrive.)
void ConnectionPool::start_idle_requests(Clock::time_point now) {
  for (int i = 0; i < n_slots_; ++i) {
    Slot& s = slots_[i];
    if (s.fd < 0) continue;
    std::uint64_t seen = s.state.load();
    if (phase_of(seen) != kIdle) continue;
    const std::int64_t got = tcp_bytes_received(s.fd);
    if (got < 0 || got <= s.idle_bytes.load()) continue;
    const double t = s.reserve ? limits_.reserve_header_timeout_s : limits_.header_timeout_s;
    s.state.compare_exchange_strong(seen, pack(kHeaders, ticks(now + seconds(t))));
  }
}

void ConnectionPool::close_lingering(Clock::time_point now) {
  char buf[4096];
  std::size_t kept = 0;
  for (auto& l : lingering_) {
    ssize_t n = 0;
    for (int i = 0;
         i < 16 && (n = ::recvfrom(l.fd, buf, sizeof buf, MSG_DONTWAIT, nullptr, nullptr)) > 0;
         ++i) {
    }
    const bool open = n > 0 || (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK));
    if (open && now < l.until)
      lingering_[kept++] = l;
    else
      ::close(l.fd);
  }
  lingering_.resize(kept);
}

bool ConnectionPool::read_by_thread(void* slot, int fd, std::int64_t n) {
  auto& s = *static_cast<Slot*>(slot);
  if (fd != s.sock) return true;
  const std::uint64_t seen = s.state.load();
  if (phase_of(seen) == kExpired) return false;  // cut: whatever else arrives reads as closed
  if (phase_of(seen) != kHeaders && phase_of(seen) != kIdle) return true;
  if ((s.header_bytes += n) <= static_cast<std::int64_t>(s.pool->limits_.max_header_bytes))
    return true;
  if (s.cut(seen)) {
    ++s.pool->headers_too_large_;
    ::shutdown(fd, SHUT_RDWR);
  }
  return false;
}

void ConnectionPool::headers_done(std::size_t body_bytes) {
  auto* s = static_cast<Slot*>(t_slot);
  if (!s) return;
  if (body_bytes == 0) {
    s->enter(kHandling);
    return;
  }
  const ConnectionLimits& l = s->pool->limits_;
  const double t = l.body_timeout_s + static_cast<double>(body_bytes) / l.min_body_rate;
  s->enter(kBody, ticks(Clock::now() + seconds(t)));
}

void ConnectionPool::handling() {
  if (auto* s = static_cast<Slot*>(t_slot)) s->enter(kHandling);
}

void ConnectionPool::response_done() {
  auto* s = static_cast<Slot*>(t_slot);
  if (!s) return;
  if (s->reserve) {  // one answer per reserve connection (httplib ignores Connection: close)
    if (s->cut(s->state.load())) ::shutdown(s->sock, SHUT_RDWR);
    return;
  }
  s->since = ticks(Clock::now());
  s->idle_bytes = tcp_bytes_received(s->sock);
  s->header_bytes = 0;
  s->enter(kIdle);
}

bool ConnectionPool::on_reserve() {
  const auto* s = static_cast<const Slot*>(t_slot);
  return s && s->reserve;
}

}  // namespace hetuav::server
