//! Flight: turning a plan's sorties into the missions airframes actually fly. Pure.
