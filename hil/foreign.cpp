#include "foreign.hpp"

extern "C" {
#include "tandem_e2e.h"
#include "tandem_proto.h"
}

namespace tandem {

namespace {
bool checks(const hal_can_frame_t &f, uint8_t sync)
{
    return f.dlc >= 6 && (f.data[4] >> 4) == (sync & 0xFu) && f.data[5] == tandem_e2e_drive_cmd(f.data, sync);
}
}  // namespace

CommandOrder::Is CommandOrder::see(const hal_can_frame_t &f, int sync)
{
    if (sync < 0) {
        return Is::kThis;
    }
    // the SYNCs it may answer, newest first: this one, those after the last taken (late), then older ones
    const int since = last_taken_ < 0 ? 255 : (uint8_t)(sync - last_taken_) - 1;
    for (int back = 0; back < 128; ++back) {
        const uint8_t s = (uint8_t)(sync - back);
        if (!checks(f, s)) {
            continue;
        }
        if (answered_.test(s) || (back > since)) {
            return Is::kSecond;  // that SYNC had its command (or one came for a later SYNC since)
        }
        answered_.set(s);
        if (back == 0) {
            last_taken_ = sync;
            return Is::kThis;
        }
        return Is::kLate;
    }
    return Is::kFailing;
}

void ForeignFrames::foreign(const std::string &what, const Note &note, const Note &alarm)
{
    if (counts_[what]++ == 0) {
        alarm(what + ": no node of this run sent it (another tool or controller on the bus); ignored");
    }
    note(what);
}

bool ForeignFrames::classify(const hal_can_frame_t &f, uint8_t sync, const Note &note, const Note &alarm)
{
    switch (f.id) {
    case TANDEM_PROTO_DRIVE_CMD_FRAME_ID: {
        switch (order_.see(f, sync)) {
        case CommandOrder::Is::kThis: return true;
        case CommandOrder::Is::kLate: return false;  // the controller's, late (the link counts it): not obeyed
        case CommandOrder::Is::kSecond:
            // two nodes answered one SYNC, and the drives took the first to come, whoever sent it
            foreign(kSecondCommand, note, alarm);
            return false;
        case CommandOrder::Is::kFailing:
            foreign("a DRIVE_CMD failing its end-to-end check (not the controller's)", note, alarm);
            return false;
        }
        return false;
    }
    case TANDEM_PROTO_SYNC_FRAME_ID:
    case TANDEM_PROTO_SYNC_END_FRAME_ID: foreign("a SYNC from another master", note, alarm); return false;
    case TANDEM_PROTO_DRIVE1_FB_FRAME_ID:
    case TANDEM_PROTO_DRIVE2_FB_FRAME_ID:
    case TANDEM_PROTO_SENSORS_FRAME_ID:
    case TANDEM_PROTO_HB_DRIVE1_FRAME_ID:
    case TANDEM_PROTO_HB_DRIVE2_FRAME_ID:
    case TANDEM_PROTO_HB_SENSORS_FRAME_ID: foreign("a plant node's frame from another node", note, alarm); return false;
    case TANDEM_PROTO_HOST_CMD_FRAME_ID:
    case TANDEM_PROTO_HOST_CMD_MAC_FRAME_ID: foreign("a HOST_CMD from another host", note, alarm); return false;
    case TANDEM_PROTO_UDS_REQUEST_FRAME_ID: foreign("a UDS request from another tester", note, alarm); return false;
    case TANDEM_PROTO_TELEMETRY_FRAME_ID:
    case TANDEM_PROTO_HOST_REPLY_FRAME_ID:
    case TANDEM_PROTO_HOST_REPLY_MAC_FRAME_ID:
    case TANDEM_PROTO_HB_CTRL_FRAME_ID:
    case TANDEM_PROTO_HB_CTRL_MAC_FRAME_ID:
    case TANDEM_PROTO_UDS_RESPONSE_FRAME_ID: return false;  // the controller's
    default: foreign("a frame of an id the DBC does not know", note, alarm); return false;
    }
}

}  // namespace tandem
