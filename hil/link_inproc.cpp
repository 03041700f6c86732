// The firmware in this process (a dlopen'ed host build): frames in by call,
// out by callback.
#include <dlfcn.h>

#include <deque>
#include <stdexcept>
#include <string>

#include "link.hpp"
#include "tandem_proto.h"

namespace tandem {

namespace {

class InprocLink : public Link {
public:
    explicit InprocLink(const LinkOptions &o)
    {
        std::string path = o.firmware_dir + "/tandem_fw_" + o.numeric + ".so";
        dl_ = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
        if (!dl_) {
            throw std::runtime_error("cannot load " + path + ": " + dlerror());
        }
        auto create = (fw_create_fn)dlsym(dl_, FW_CREATE_SYMBOL);
        frame_ = (fw_frame_fn)dlsym(dl_, FW_FRAME_SYMBOL);
        destroy_ = (fw_destroy_fn)dlsym(dl_, FW_DESTROY_SYMBOL);
        set_applied_ = (fw_set_applied_fn)dlsym(dl_, FW_SET_APPLIED_SYMBOL);
        if (!create || !frame_ || !destroy_) {
            throw std::runtime_error(path + " lacks the firmware entry points");
        }
        char err[512] = "";
        fw_ = create(o.params_path.c_str(), o.key ? o.key->bytes.data() : nullptr, o.session, &InprocLink::on_send,
                     o.trace ? &InprocLink::on_trace : nullptr, this, err, sizeof err);
        if (!fw_) {
            throw std::runtime_error(std::string("firmware refused its parameters: ") + err);
        }
    }
    ~InprocLink() override
    {
        if (fw_) {
            destroy_(fw_);
        }
        if (dl_) {
            dlclose(dl_);
        }
    }
    void send(const hal_can_frame_t &f) override { frame_(fw_, &f); }
    void set_applied(int32_t a, int32_t b) override
    {
        if (set_applied_) {
            set_applied_(fw_, a, b);
        }
    }
    bool wait_boot(int) override
    {
        bool got = false;
        while (!out_.empty()) {
            got = got || out_.front().id == TANDEM_PROTO_HB_CTRL_FRAME_ID;
            out_.pop_front();
        }
        return got;
    }
    bool wait_command(ControllerOutput &out, int, int sync) override
    {
        order_.cycle_starts(sync);
        while (!out_.empty()) {
            out.frames.push_back(out_.front());
            if (out_.front().id == TANDEM_PROTO_DRIVE_CMD_FRAME_ID) {
                const CommandOrder::Is is = order_.see(out_.front(), sync);
                out.command = out.command || is == CommandOrder::Is::kThis;
                out.stale += is == CommandOrder::Is::kLate;
            }
            out_.pop_front();
        }
        if (out.command && have_trace_) {
            out.trace = trace_;
            out.have_trace = true;
            have_trace_ = false;
        }
        return out.command;
    }

private:
    static void on_send(void *ctx, const hal_can_frame_t *f) { static_cast<InprocLink *>(ctx)->out_.push_back(*f); }
    static void on_trace(void *ctx, const fw_trace_t *t)
    {
        auto *self = static_cast<InprocLink *>(ctx);
        self->trace_ = *t;
        self->have_trace_ = true;
    }
    void *dl_ = nullptr;
    void *fw_ = nullptr;
    fw_frame_fn frame_ = nullptr;
    fw_destroy_fn destroy_ = nullptr;
    fw_set_applied_fn set_applied_ = nullptr;
    std::deque<hal_can_frame_t> out_;
    fw_trace_t trace_{};
    bool have_trace_ = false;
};

}  // namespace

std::unique_ptr<Link> open_inproc_link(const LinkOptions &o) { return std::make_unique<InprocLink>(o); }

}  // namespace tandem
