//! What the two downloads (`spec` and `pipelined`) share: which of a vehicle's messages answer
//! a download, how a complete one is ended, and how one that gave up names what is missing.

use crate::link::transfer::{Peer, ack, for_us, is_mission};
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavMessage, MavMissionResult};

/// Copies of the final MISSION_ACK: at 20 % loss all three are lost with 0.8 %. PX4 stays busy
/// for 5 s after a download unless it gets one, and then refuses a clear or an upload.
pub(crate) const FINAL_ACKS: usize = 3;

/// Where a download is: waiting for the count, asking for items, or ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Phase {
    List,
    Items,
    Done,
}

/// A vehicle's message that answers a download of the mission addressed to us.
pub(crate) enum Answer<'a> {
    Count(u16),
    Item(&'a MISSION_ITEM_INT_DATA),
    /// A MISSION_ACK that refuses or ends the download. ACCEPTED is not one (it answers an
    /// upload), nor INVALID_SEQUENCE (ArduPilot's answer to a late copy of an upload's item).
    Refusal(MavMissionResult),
}

/// `msg` as an answer to a download, if it is one; the sender is the machine's to check.
pub(crate) fn answer(msg: &MavMessage) -> Option<Answer<'_>> {
    match msg {
        MavMessage::MISSION_COUNT(c)
            if for_us(c.target_system, c.target_component) && is_mission(c.mission_type) =>
        {
            Some(Answer::Count(c.count))
        }
        MavMessage::MISSION_ITEM_INT(it)
            if for_us(it.target_system, it.target_component) && is_mission(it.mission_type) =>
        {
            Some(Answer::Item(it))
        }
        MavMessage::MISSION_ACK(a)
            if for_us(a.target_system, a.target_component)
                && is_mission(a.mission_type)
                && a.mavtype != MavMissionResult::MAV_MISSION_ACCEPTED
                && a.mavtype != MavMissionResult::MAV_MISSION_INVALID_SEQUENCE =>
        {
            Some(Answer::Refusal(a.mavtype))
        }
        _ => None,
    }
}

/// Ends a download that holds every item: the final ACK goes out and the items come back in
/// order.
pub(crate) fn finish(
    peer: Peer,
    items: &[Option<MISSION_ITEM_INT_DATA>],
    out: &mut Vec<MavMessage>,
) -> Vec<MISSION_ITEM_INT_DATA> {
    let done = ack(peer, MavMissionResult::MAV_MISSION_ACCEPTED);
    out.extend(std::iter::repeat_n(done, FINAL_ACKS));
    items.iter().flatten().cloned().collect()
}

/// The step a download that gave up waiting for item `seq` names.
pub(crate) fn never_arrived(seq: usize, items: &[Option<MISSION_ITEM_INT_DATA>]) -> String {
    format!(
        "item {seq} of {} never arrived ({} of {} received)",
        items.len(),
        items.iter().flatten().count(),
        items.len()
    )
}
