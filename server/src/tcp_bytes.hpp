// How many bytes a TCP socket has received so far (TCP_INFO's tcpi_bytes_received), in a
// translation unit of its own: <linux/tcp.h> and the C library's <netinet/tcp.h> (which httplib
// includes) define the same names. Private to server/.
#pragma once

#include <cstdint>

namespace hetuav::server {

/// Bytes received on `fd`, or -1 when the socket cannot tell (not TCP, closed).
std::int64_t tcp_bytes_received(int fd);

}  // namespace hetuav::server
