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

Answer answers(const hal_can_frame_t &f, int sync, int since)
{
    if (sync < 0) {
        return Answer::kThis;
    }
    if (checks(f, (uint8_t)sync)) {
        return Answer::kThis;
    }
    for (int back = 1; back <= since && back < 256; ++back) {  // a stalled controller's, for an earlier SYNC
        if (checks(f, (uint8_t)(sync - back))) {
            return Answer::kLate;
        }
    }
    return Answer::kForeign;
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
        switch (answers(f, sync, last_sync_ < 0 ? 255 : (uint8_t)(sync - last_sync_))) {
        case Answer::kLate: return false;  // the controller's, late (the link counts it): not obeyed
        case Answer::kForeign:
            foreign("a DRIVE_CMD failing its end-to-end check (not the controller's)", note, alarm);
            return false;
        case Answer::kThis: break;
        }
        if (command_taken_) {
            foreign("a second DRIVE_CMD answering one SYNC (a second controller)", note, alarm);
            return false;
        }
        command_taken_ = true;
        last_sync_ = sync;
        return true;
    }
    case TANDEM_PROTO_SYNC_FRAME_ID:
    case TANDEM_PROTO_SYNC_END_FRAME_ID: foreign("a SYNC from another master", note, alarm); return false;
    case TANDEM_PROTO_DRIVE1_FB_FRAME_ID:
    case TANDEM_PROTO_DRIVE2_FB_FRAME_ID:
    case TANDEM_PROTO_SENSORS_FRAME_ID:
    case TANDEM_PROTO_HB_DRIVE1_FRAME_ID:
    case TANDEM_PROTO_HB_DRIVE2_FRAME_ID:
    case TANDEM_PROTO_HB_SENSORS_FRAME_ID: foreign("a plant node's frame from another node", note, alarm); return false;
    case TANDEM_PROTO_HOST_CMD_FRAME_ID: foreign("a HOST_CMD from another host", note, alarm); return false;
    case TANDEM_PROTO_UDS_REQUEST_FRAME_ID: foreign("a UDS request from another tester", note, alarm); return false;
    case TANDEM_PROTO_TELEMETRY_FRAME_ID:
    case TANDEM_PROTO_HOST_REPLY_FRAME_ID:
    case TANDEM_PROTO_HB_CTRL_FRAME_ID:
    case TANDEM_PROTO_UDS_RESPONSE_FRAME_ID: return false;  // the controller's
    default: foreign("a frame of an id the DBC does not know", note, alarm); return false;
    }
}

}  // namespace tandem
