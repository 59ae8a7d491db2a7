// The service's connection model, wrapped around cpp-httplib 0.11.4 (which gives every
// accepted connection a task on a fixed pool and times out each read on its own, so that a
// client dribbling a byte per read timeout holds a thread for ever):
//   - a new connection waits for its request's headers without a thread: one watchdog thread
//     peeks at every waiting socket (epoll) and hands the connection to a thread once its
//     headers are complete (a dribbler after a few arrivals), or closes it (408) when the
//     header deadline passes first;
//   - an on-demand pool of threads serves the connections handed over, up to max_connections
//     open (idle threads above the kept minimum exit);
//   - at the limit, the connection that has waited longest for its headers (or idled longest
//     between requests) gives its place to a newcomer;
//   - beyond that a small health reserve (connections that may only ask /livez, /readyz
//     or /metrics, with a short header deadline), and beyond that a fast refusal: a canned 503
//     problem and close;
//   - the same watchdog shuts the socket of a served connection past its deadline: a keep-alive
//     connection's next request's headers (from its first byte), or a body (a base plus the
//     length at a minimum rate).
// httplib hands its task queue an opaque closure; the accepted socket is learnt from accept()
// itself, which this library interposes with recv() (the header budget) and close() (a
// closed socket's number is no longer the pool's): connections.cpp. Private to server/.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace httplib {
class TaskQueue;
}

namespace hetuav::server {

struct ConnectionLimits {
  int min_threads = 8;                    ///< threads kept when idle
  int max_connections = 1024;             ///< connections served at once
  int health_reserve = 16;                ///< more connections, for health routes only
  double header_timeout_s = 5.0;          ///< total time to receive a request's headers
  double reserve_header_timeout_s = 1.0;  ///< the same on a reserve connection
  double body_timeout_s = 5.0;            ///< base time to receive a body ...
  double min_body_rate = 65536.0;         ///< ... plus its length at this many bytes per second
  /// Bytes a request's headers may take (httplib buffers a header line without bound);
  /// beyond, the connection is closed.
  std::size_t max_header_bytes = 65536;
  double idle_thread_s = 30.0;  ///< an idle thread above min_threads exits after this
  double tick_s = 0.05;         ///< watchdog period (the deadlines' resolution)
  /// At the limit, a connection waiting this long for its headers (or idle this long between
  /// requests) gives its place to a newcomer.
  double evict_after_s = 0.05;
  /// Written to a refused connection before it is closed (a 503 problem), and to one whose
  /// headers did not come in time (a 408 problem). Empty on TLS ports, where plain text would
  /// not be understood; there a connection is handed to a thread at its first byte (the
  /// handshake), and the header deadline is enforced by shutting the socket.
  std::string refusal, header_timeout;
  bool tls = false;

  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

class ConnectionPool {
 public:
  struct Stats {
    int open = 0;          ///< connections open (reserve included)
    int waiting = 0;       ///< of which waiting for their first request's headers
    int reserve_open = 0;  ///< of which on the health reserve
    int threads = 0;       ///< threads alive
    std::uint64_t accepted = 0, refused = 0, evicted = 0, header_timeouts = 0, body_timeouts = 0,
                  headers_too_large = 0;
  };

  explicit ConnectionPool(ConnectionLimits limits);
  ~ConnectionPool();
  ConnectionPool(const ConnectionPool&) = delete;
  ConnectionPool& operator=(const ConnectionPool&) = delete;

  /// A task queue for httplib's listen loop (httplib owns and deletes it; its shutdown()
  /// waits until every connection of this pool has ended).
  httplib::TaskQueue* new_task_queue();
  Stats stats() const;

  // What the request side tells the pool about the calling thread's connection; no-ops on a
  // thread that is not serving a connection of a pool.
  /// The request's headers are in; `body_bytes` follow (0: none).
  static void headers_done(std::size_t body_bytes);
  /// The body is in: the request is being handled (no deadline).
  static void handling();
  /// The response is written: the connection waits for its next request.
  static void response_done();
  /// Whether the calling thread's connection is on the health reserve.
  static bool on_reserve();

  /// Whether accept(), recv() and close() are interposed (false: a link that lost them).
  static bool accept_hook_active();

  // The hooks of connections.cpp, for the calling thread's connection `slot`:
  /// httplib read n bytes from fd; false when that puts the request's headers over
  /// max_header_bytes (the connection is then cut).
  static bool read_by_thread(void* slot, int fd, std::int64_t n);
  /// httplib is closing fd: once it is the connection's, the pool never touches the number.
  static void closed_by_thread(void* slot, int fd);

 private:
  class Queue;
  struct Slot;
  struct Job {
    std::function<void()> fn;
    int slot;
  };

  void enqueue(std::function<void()> fn);
  void drain();
  void worker();
  enum class Room { kNone, kServed, kReserve };
  /// Closes a connection to make room for a newcomer, if one may be closed; says which kind
  /// of place it freed.
  Room make_room(std::chrono::steady_clock::time_point now);
  void dispatch(int slot);
  void release(int slot);
  void close_waiting(int slot, const std::string& last_words);
  void refuse(int fd);
  void linger(int fd, const std::string& last_words);
  void watchdog();
  void check_waiting(int slot, bool peer_done);
  void expire_due(std::chrono::steady_clock::time_point now);
  void start_idle_requests(std::chrono::steady_clock::time_point now);
  void close_lingering(std::chrono::steady_clock::time_point now);

  const ConnectionLimits limits_;
  const int n_slots_;
  std::unique_ptr<Slot[]> slots_;

  mutable std::mutex mu_;
  std::condition_variable work_cv_, done_cv_;
  std::deque<Job> jobs_;
  std::vector<int> free_;        ///< free slot indices
  std::vector<int> slot_of_fd_;  ///< -1 or the slot serving that descriptor
  struct Lingering {
    int fd;
    std::chrono::steady_clock::time_point until;
  };
  std::vector<Lingering> lingering_;  ///< refused sockets read until EOF before their close
  // Changed under mu_; atomic so that stats() (the /metrics route) never waits for mu_.
  std::atomic<int> open_{0}, reserve_open_{0}, waiting_{0}, threads_{0};
  int idle_ = 0;
  int epoll_fd_ = -1;
  bool stopping_ = false;
  std::atomic<std::uint64_t> accepted_{0}, refused_{0}, evicted_{0}, header_timeouts_{0},
      body_timeouts_{0}, headers_too_large_{0};
  std::thread watchdog_;
};

}  // namespace hetuav::server
