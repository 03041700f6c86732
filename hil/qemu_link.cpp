// qemu_link.cpp - the processor-in-the-loop link (--controller qemu): the controller's Cortex-M4 image
// (tandem_pil_an386.elf: ports/cortexm/main.c on an386_board.c) on QEMU's mps2-an386, its CAN bus SLCAN
// ("tIIILDD..\r" each way, a classic frame with an 11-bit id) in raw Ethernet frames on the board's LAN9118,
// whose other end is a QEMU datagram backend on a Unix socket this link holds: a cycle's frames go in one
// packet, which QEMU puts into the controller's receive FIFO at once (its UART, the board's other carrier,
// moves a byte per pass of QEMU's main loop: too slow for real time). The HIL is the only other node on
// that bus. QEMU runs in a folder of its own, where semihosting finds what a board's flash and jumpers would
// hold: pil.key (the bus key) and, in lock-step, pil.lockstep (the cycle's deadline is the bus's) and
// pil.cost (the node's own instruction counts per cycle, written there; a benchmark's figure, no verdict's).
#include "link.hpp"

#include "child.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <deque>
#include <fstream>
#include <stdexcept>

#include "slcan.h"
#include "tandem_proto.h"

namespace tandem {

namespace {

// the Ethernet carrier (an386_board.c): broadcast frames of IEEE's local experimental type, SLCAN lines in
// their payload, NUL-padded to Ethernet's shortest payload, at most Ethernet's longest
constexpr size_t kEthHeader = 14, kEthMinPayload = 46, kEthMaxPayload = 1500;
constexpr uint8_t kEthType[2] = {0x88, 0xB5};
constexpr uint8_t kHostMac[6] = {0x02, 0x54, 0x4E, 0x44, 0x00, 0x02};  // locally administered, "TND" 2

class QemuLink : public Link {
public:
    explicit QemuLink(const LinkOptions &o) : image_(o.qemu_image)
    {
        char tmpl[] = "/tmp/tandem-pil-XXXXXX";
        if (!mkdtemp(tmpl)) {
            throw std::runtime_error(std::string("cannot make a folder for QEMU: ") + std::strerror(errno));
        }
        dir_ = tmpl;
        if (o.key) {
            std::string hex;
            for (uint8_t b : o.key->bytes) {
                static const char h[] = "0123456789abcdef";
                hex += h[b >> 4];
                hex += h[b & 15];
            }
            write_file("pil.key", hex, 0600);  // (a failure removes the folder and what is in it: cleanup)
        }
        if (o.qemu_lockstep) {
            write_file("pil.lockstep", "", 0644);
        }
        const std::string ours = dir_ + "/hil.sock", theirs = dir_ + "/qemu.sock";
        fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
        if (fd_ < 0 || !bind_to(fd_, ours)) {
            const std::string why = std::strerror(errno);
            cleanup();
            throw std::runtime_error("cannot make the PIL link's socket: " + why);
        }
        std::vector<std::string> args = {"qemu-system-arm", "-M", "mps2-an386", "-nographic", "-monitor", "none",
                                         "-semihosting-config", "enable=on,target=native", "-kernel", image_,
                                         "-serial", "null", "-netdev",
                                         "dgram,id=can,local.type=unix,local.path=" + theirs +
                                             ",remote.type=unix,remote.path=" + ours,
                                         "-net", "nic,model=lan9118,netdev=can"};
        if (o.qemu_lockstep) {
            // one instruction a virtual nanosecond: SysTick's counts are instructions (pil.cost); while the
            // core sleeps, virtual time goes at the wall clock's pace
            args.insert(args.end(), {"-icount", "shift=0"});
        }
        std::vector<char *> argv;
        for (auto &a : args) {
            argv.push_back(a.data());
        }
        argv.push_back(nullptr);
        const std::string err_path = dir_ + "/qemu.err";
        const pid_t parent = getpid();
        qemu_.pid = fork();
        if (qemu_.pid == 0) {
            // QEMU ends with the HIL however the HIL ends (a SIGKILL too), in a process group of its own (a
            // terminal's Ctrl-C reaches the HIL alone, which stops QEMU), in its folder, quiet on stdout
            prctl(PR_SET_PDEATHSIG, SIGKILL);
            if (getppid() != parent) {
                _exit(127);
            }
            setpgid(0, 0);
            const int out = open("/dev/null", O_WRONLY), err = open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
            if (out < 0 || err < 0 || chdir(dir_.c_str()) != 0 || dup2(out, 1) < 0 || dup2(err, 2) < 0) {
                _exit(127);
            }
            execvp(argv[0], argv.data());
            dprintf(2, "cannot start qemu-system-arm: %s (./tandem installs qemu-system-arm)\n", std::strerror(errno));
            _exit(127);
        }
        if (qemu_.pid < 0) {
            cleanup();
            throw std::runtime_error(std::string("cannot start qemu-system-arm: ") + std::strerror(errno));
        }
        // QEMU makes its socket as it starts; the link's datagrams go there
        bool linked = false;
        sockaddr_un a{};
        unix_addr(theirs, a);  // (as long as ours, which bound)
        for (int k = 0; k < 1000 && !linked; ++k) {
            linked = connect(fd_, reinterpret_cast<sockaddr *>(&a), sizeof a) == 0;
            if (linked || firmware_gone()) {
                break;
            }
            usleep(10000);
        }
        if (!linked) {
            const std::string why = qemu_said();
            const bool gone = firmware_gone();
            qemu_.stop();
            cleanup();
            throw std::runtime_error(std::string(gone ? "QEMU ended before it opened its CAN link"
                                                      : "QEMU did not open its CAN link within 10 s") +
                                     (why.empty() ? "" : ": " + why));
        }
        fcntl(fd_, F_SETFL, fcntl(fd_, F_GETFL) | O_NONBLOCK);
    }
    ~QemuLink() override { finish(); }

    void send(const hal_can_frame_t &f) override { send_all({f}); }
    // a cycle's frames in one packet (as many as Ethernet's longest payload takes, then the next)
    void send_all(const std::vector<hal_can_frame_t> &frames) override
    {
        std::string lines;
        for (const auto &f : frames) {
            char text[SLCAN_LINE_MAX];
            const std::string line(text, slcan_format(&f, text));
            if (lines.size() + line.size() > kEthMaxPayload) {
                send_packet(lines);
                lines.clear();
            }
            lines += line;
        }
        if (!lines.empty()) {
            send_packet(lines);
        }
    }
    int recv(hal_can_frame_t &f, int timeout_ms) override { return recv_us(f, timeout_ms * 1000L); }
    // the same to the microsecond (a wait to a deadline inside a millisecond: ProcessLink's note)
    int recv_us(hal_can_frame_t &f, long timeout_us)
    {
        const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(timeout_us);
        for (;;) {
            if (!frames_.empty()) {
                f = frames_.front();
                frames_.pop_front();
                return 1;
            }
            if (fd_ < 0) {
                return -1;
            }
            const long left = (long)std::chrono::duration_cast<std::chrono::microseconds>(
                                  until - std::chrono::steady_clock::now()).count();
            struct pollfd p = {fd_, POLLIN, 0};
            const timespec ts = {std::max(left, 0L) / 1000000L, (std::max(left, 0L) % 1000000L) * 1000L};
            const int r = ppoll(&p, 1, &ts, nullptr);
            if (r < 0 && errno == EINTR) {
                return 0;
            }
            if (r <= 0) {
                return r < 0 ? -1 : 0;
            }
            uint8_t buf[2048];
            const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
            if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
                continue;
            }
            if (n < 0) {
                close(fd_);
                fd_ = -1;
                return -1;
            }
            if ((size_t)n < kEthHeader || buf[12] != kEthType[0] || buf[13] != kEthType[1]) {
                continue;  // not the CAN link's
            }
            for (ssize_t k = (ssize_t)kEthHeader; k < n && buf[k] != 0; ++k) {  // up to the padding
                take((char)buf[k]);
            }
            take('\r');  // a line ends with its packet
            if (!key_gone_ && !frames_.empty()) {
                // the image read its key before its first frame: the copy goes (as a board's provisioning)
                unlink((dir_ + "/pil.key").c_str());
                key_gone_ = true;
            }
        }
    }
    bool wait_boot(int timeout_ms) override
    {
        hal_can_frame_t f;
        for (int waited = 0; waited < timeout_ms; waited += 20) {
            const int r = recv(f, 20);
            if (r < 0) {
                return false;
            }
            if (r == 1 && f.id == TANDEM_PROTO_HB_CTRL_FRAME_ID) {
                frames_.push_front(f);
                return true;
            }
        }
        return false;
    }
    bool wait_command(ControllerOutput &out, int timeout_ms, int sync) override
    {
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
        order_.cycle_starts(sync);
        for (;;) {
            const long left = (long)std::chrono::duration_cast<std::chrono::microseconds>(
                                  deadline - std::chrono::steady_clock::now()).count();
            if (left <= 0) {
                return false;
            }
            hal_can_frame_t f;
            const int r = recv_us(f, std::min(left, 20000L));
            if (r < 0) {
                return false;
            }
            if (r == 0) {
                if (firmware_gone() || g_stop_signal) {
                    return false;
                }
                continue;
            }
            out.frames.push_back(f);
            if (f.id != TANDEM_PROTO_DRIVE_CMD_FRAME_ID) {
                continue;
            }
            const CommandOrder::Is is = order_.see(f, sync);
            if (is == CommandOrder::Is::kLate) {
                ++out.stale;
            } else if (is == CommandOrder::Is::kThis) {
                out.command = true;
                return true;
            }
        }
    }
    bool firmware_gone() override { return qemu_.gone(); }
    void kill_firmware() override { qemu_.kill_now(); }
    int finish() override
    {
        if (fd_ >= 0) {
            close(fd_);
            fd_ = -1;
        }
        qemu_.stop();
        if (!dir_.empty()) {
            costs_ = read_file("pil.cost");
        }
        cleanup();
        return 0;  // QEMU ends on the HIL's SIGTERM: not the node's exit status
    }
    std::string node_costs() const override { return costs_; }
    std::string where() const override { return "qemu:mps2-an386 (" + image_ + ")"; }

private:
    void take(char c)
    {
        if (c == '\r' || c == '\n' || c == '\a') {  // (a bell: the image refused a command line)
            hal_can_frame_t f{};
            if (slcan_parse(line_.data(), (uint32_t)line_.size(), &f)) {
                frames_.push_back(f);
            }
            line_.clear();
        } else if (line_.size() < 64) {
            line_ += c;
        }
    }
    // SLCAN lines into the link, one packet, waiting 1 s at most for QEMU to take it (a guest that stopped
    // reading its FIFO: a fault's endless loop) and never past a SIGINT or SIGTERM: a packet that does not
    // go is dropped, and the controller then misses its deadline (the run reports that)
    void send_packet(const std::string &lines)
    {
        std::string pkt(kEthHeader + std::max(lines.size(), kEthMinPayload), '\0');
        for (size_t k = 0; k < 6; ++k) {
            pkt[k] = (char)0xFF;  // broadcast: a bus
            pkt[6 + k] = (char)kHostMac[k];
        }
        pkt[12] = (char)kEthType[0];
        pkt[13] = (char)kEthType[1];
        pkt.replace(kEthHeader, lines.size(), lines);
        const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
        while (fd_ >= 0) {
            if (::send(fd_, pkt.data(), pkt.size(), MSG_DONTWAIT) == (ssize_t)pkt.size()) {
                return;
            }
            if (errno != EAGAIN && errno != EINTR) {
                return;  // QEMU is gone: the next receive says so
            }
            struct pollfd p = {fd_, POLLOUT, 0};
            if (g_stop_signal || std::chrono::steady_clock::now() > until || (poll(&p, 1, 20) < 0 && errno != EINTR)) {
                return;
            }
        }
    }
    // a Unix socket's address: false (ENAMETOOLONG) where the path does not fit
    static bool unix_addr(const std::string &path, sockaddr_un &a)
    {
        a = sockaddr_un{};
        a.sun_family = AF_UNIX;
        if (path.size() >= sizeof a.sun_path) {
            errno = ENAMETOOLONG;
            return false;
        }
        std::snprintf(a.sun_path, sizeof a.sun_path, "%s", path.c_str());
        return true;
    }
    static bool bind_to(int fd, const std::string &path)
    {
        sockaddr_un a;
        return unix_addr(path, a) && bind(fd, reinterpret_cast<sockaddr *>(&a), sizeof a) == 0;
    }
    void write_file(const std::string &name, const std::string &text, mode_t mode)
    {
        const std::string path = dir_ + "/" + name;
        const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, mode);
        if (fd < 0 || write(fd, text.data(), text.size()) != (ssize_t)text.size()) {
            if (fd >= 0) {
                close(fd);
            }
            const std::string why = std::strerror(errno);
            cleanup();
            throw std::runtime_error("cannot write " + path + ": " + why);
        }
        close(fd);
    }
    std::string read_file(const std::string &name) const
    {
        std::ifstream f(dir_ + "/" + name, std::ios::binary);
        return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
    }
    std::string qemu_said() const
    {
        std::string s = read_file("qemu.err");
        while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) {
            s.pop_back();
        }
        return s.substr(0, 400);
    }
    void cleanup()
    {
        if (fd_ >= 0) {
            close(fd_);
            fd_ = -1;
        }
        if (dir_.empty()) {
            return;
        }
        for (const char *n : {"pil.key", "pil.lockstep", "pil.cost", "hil.sock", "qemu.sock", "qemu.err"}) {
            unlink((dir_ + "/" + n).c_str());
        }
        rmdir(dir_.c_str());
        dir_.clear();
    }

    std::string image_, dir_, line_, costs_;
    std::deque<hal_can_frame_t> frames_;
    int fd_ = -1;
    Child qemu_;
    bool key_gone_ = false;
};

}  // namespace

std::unique_ptr<Link> open_qemu_link(const LinkOptions &o) { return std::make_unique<QemuLink>(o); }

}  // namespace tandem
