// qemu_link.cpp - the processor-in-the-loop link (--controller qemu): the controller's Cortex-M4 image
// (tandem_pil_an386.elf: ports/cortexm/main.c on an386_board.c) on QEMU's mps2-an386, its CAN bus an SLCAN
// link on the emulated UART0, whose other end is a QEMU character device (a Unix socket) this link speaks
// SLCAN on: "tIIILDD..\r" each way, a classic frame with an 11-bit id. The HIL is the only other node on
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

#include "tandem_proto.h"

namespace tandem {

namespace {

constexpr int kLargestId = (1 << 11) - 1;  // classic CAN's 11-bit identifiers (SLCAN's 't' frames)

int hexval(char c)
{
    return c >= '0' && c <= '9' ? c - '0' : (c >= 'A' && c <= 'F' ? c - 'A' + 10 : (c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1));
}

void slcan_put(std::string &out, const hal_can_frame_t &f)
{
    static const char hex[] = "0123456789ABCDEF";
    const int dlc = f.dlc > 8 ? 8 : f.dlc;
    out += 't';
    out += hex[(f.id >> 8) & 7];
    out += hex[(f.id >> 4) & 15];
    out += hex[f.id & 15];
    out += hex[dlc];
    for (int k = 0; k < dlc; ++k) {
        out += hex[f.data[k] >> 4];
        out += hex[f.data[k] & 15];
    }
    out += '\r';
}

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
            write_file("pil.key", hex, 0600);
        }
        if (o.qemu_lockstep) {
            write_file("pil.lockstep", "", 0644);
        }
        const std::string sock = dir_ + "/can.sock";
        std::vector<std::string> args = {"qemu-system-arm", "-M", "mps2-an386", "-nographic", "-monitor", "none",
                                         "-semihosting-config", "enable=on,target=native", "-kernel", image_,
                                         "-chardev", "socket,id=can,path=" + sock + ",server=on,wait=on",
                                         "-serial", "chardev:can"};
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
        // QEMU makes the socket and waits for its client before the image runs
        for (int k = 0; k < 1000 && fd_ < 0; ++k) {
            const int s = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
            sockaddr_un a{};
            a.sun_family = AF_UNIX;
            std::snprintf(a.sun_path, sizeof a.sun_path, "%s", sock.c_str());
            if (connect(s, reinterpret_cast<sockaddr *>(&a), sizeof a) == 0) {
                fd_ = s;
                break;
            }
            close(s);
            if (firmware_gone()) {
                break;
            }
            usleep(10000);
        }
        if (fd_ < 0) {
            const std::string why = qemu_said();
            qemu_.stop();
            cleanup();
            throw std::runtime_error("QEMU did not open its CAN link within 10 s" + (why.empty() ? "" : ": " + why));
        }
        fcntl(fd_, F_SETFL, fcntl(fd_, F_GETFL) | O_NONBLOCK);
    }
    ~QemuLink() override { finish(); }

    void send(const hal_can_frame_t &f) override
    {
        std::string out;
        slcan_put(out, f);
        write_all(out);
    }
    void send_all(const std::vector<hal_can_frame_t> &frames) override
    {
        std::string out;
        for (const auto &f : frames) {
            slcan_put(out, f);
        }
        write_all(out);
    }
    int recv(hal_can_frame_t &f, int timeout_ms) override
    {
        const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
        for (;;) {
            if (!frames_.empty()) {
                f = frames_.front();
                frames_.pop_front();
                return 1;
            }
            if (fd_ < 0) {
                return -1;
            }
            const int left = (int)std::chrono::duration_cast<std::chrono::milliseconds>(
                                 until - std::chrono::steady_clock::now()).count();
            struct pollfd p = {fd_, POLLIN, 0};
            const int r = poll(&p, 1, std::max(left, 0));
            if (r < 0 && errno == EINTR) {
                return 0;
            }
            if (r <= 0) {
                return r < 0 ? -1 : 0;
            }
            char buf[4096];
            const ssize_t n = read(fd_, buf, sizeof buf);
            if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
                continue;
            }
            if (n <= 0) {
                close(fd_);
                fd_ = -1;
                return -1;
            }
            for (ssize_t k = 0; k < n; ++k) {
                take(buf[k]);
            }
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
            const int left = (int)std::chrono::duration_cast<std::chrono::milliseconds>(
                                 deadline - std::chrono::steady_clock::now()).count();
            if (left < 0) {
                return false;
            }
            hal_can_frame_t f;
            const int r = recv(f, std::min(left, 20));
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
            if (!line_.empty() && line_[0] == 't' && line_.size() >= 5) {
                hal_can_frame_t f{};
                int id = 0;
                for (int k = 1; k <= 3 && id >= 0; ++k) {
                    const int v = hexval(line_[k]);
                    id = v < 0 ? -1 : id * 16 + v;
                }
                const int dlc = hexval(line_[4]);
                bool ok = id >= 0 && id <= kLargestId && dlc >= 0 && dlc <= 8 && line_.size() == 5u + 2u * (size_t)dlc;
                for (int k = 0; ok && k < dlc; ++k) {
                    const int hi = hexval(line_[5 + 2 * k]), lo = hexval(line_[6 + 2 * k]);
                    ok = hi >= 0 && lo >= 0;
                    f.data[k] = (uint8_t)(hi * 16 + lo);
                }
                if (ok) {
                    f.id = (uint32_t)id;
                    f.dlc = (uint8_t)dlc;
                    frames_.push_back(f);
                }
            }
            line_.clear();
        } else if (line_.size() < 64) {
            line_ += c;
        }
    }
    // a cycle's frames into the link, waiting 1 s at most for QEMU to take them (a guest that stopped reading
    // its UART: a fault's endless loop) and never past a SIGINT or SIGTERM: what does not go is dropped and
    // counted, the controller then misses its deadline
    void write_all(const std::string &s)
    {
        size_t off = 0;
        const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
        while (fd_ >= 0 && off < s.size()) {
            const ssize_t w = write(fd_, s.data() + off, s.size() - off);
            if (w > 0) {
                off += (size_t)w;
                continue;
            }
            if (w < 0 && errno != EAGAIN && errno != EINTR) {
                return;  // QEMU is gone: the next receive says so
            }
            struct pollfd p = {fd_, POLLOUT, 0};
            if (g_stop_signal || std::chrono::steady_clock::now() > until || (poll(&p, 1, 20) < 0 && errno != EINTR)) {
                ++dropped_;
                return;
            }
        }
    }
    void write_file(const std::string &name, const std::string &text, mode_t mode)
    {
        const std::string path = dir_ + "/" + name;
        const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, mode);
        if (fd < 0 || write(fd, text.data(), text.size()) != (ssize_t)text.size()) {
            if (fd >= 0) {
                close(fd);
            }
            throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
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
        if (dir_.empty()) {
            return;
        }
        for (const char *n : {"pil.key", "pil.lockstep", "pil.cost", "can.sock", "qemu.err"}) {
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
    long dropped_ = 0;  // writes given up on (the guest did not read its UART for a second)
};

}  // namespace

std::unique_ptr<Link> open_qemu_link(const LinkOptions &o) { return std::make_unique<QemuLink>(o); }

}  // namespace tandem
