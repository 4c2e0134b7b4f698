//! The MAVLink mission protocol over UDP: upload, download, clear and verify, one task per vehicle.
