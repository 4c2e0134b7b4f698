//! The whole fleet at once: one tokio task and one connection per vehicle, each finding its
//! vehicle by heartbeat, uploading, and (if asked) reading the mission back to compare.
//! Progress goes to a callback (the CLI draws it); results come back in the order given.

use super::conn::Link;
use super::download::Download;
use super::signing::SigningKey;
use super::upload::{Upload, UploadReport};
use super::verify::{self, VerifyReport};
use super::{LinkError, Progress, Timing};
use mavlink::dialects::common::MISSION_ITEM_INT_DATA;
use std::sync::Arc;
use std::time::Duration;
use tokio::time::Instant;

/// One vehicle's upload.
#[derive(Debug, Clone)]
pub struct Job {
    /// The name shown to the user (a sortie or airframe id).
    pub id: String,
    /// Our side of the link, as a `mavlink` crate connection string.
    pub url: String,
    /// The vehicle's system id; `None` takes the first vehicle heard.
    pub sysid: Option<u8>,
    pub mission: Vec<MISSION_ITEM_INT_DATA>,
}

#[derive(Debug, Clone)]
pub struct Options {
    pub timing: Timing,
    pub verify: bool,
    pub key: Option<SigningKey>,
    /// How long to wait for the first heartbeat.
    pub heartbeat_wait: Duration,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            timing: Timing::default(),
            verify: false,
            key: None,
            heartbeat_wait: Duration::from_secs(10),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Connecting,
    Uploading,
    Verifying,
}

#[derive(Debug, Clone)]
pub enum Event {
    Stage(Stage),
    Progress(Stage, Progress),
    Finished(Result<String, String>),
}

pub type Events = Arc<dyn Fn(usize, Event) + Send + Sync>;

#[derive(Debug)]
pub struct Summary {
    pub upload: UploadReport,
    pub verified: Option<VerifyReport>,
}

#[derive(Debug)]
pub struct Outcome {
    pub id: String,
    pub sysid: Option<u8>,
    pub items: usize,
    pub result: Result<Summary, LinkError>,
    pub retries: u32,
    /// The transfer's time (upload and verify), from the first message after the vehicle's
    /// heartbeat was heard to the end.
    pub seconds: f64,
}

/// The vehicle's sysid, the result, the resends, and when the transfer began (after the
/// heartbeat was heard).
async fn upload_one(
    index: usize,
    job: &Job,
    opts: &Options,
    events: &Events,
) -> (Option<u8>, Result<Summary, LinkError>, u32, Option<Instant>) {
    let mut retries = 0;
    let mut sysid = job.sysid;
    let mut began = None;
    let r = async {
        events(index, Event::Stage(Stage::Connecting));
        let mut link = Link::open(&job.url, opts.key.as_ref()).await?;
        let peer = link.find_vehicle(job.sysid, opts.heartbeat_wait).await?;
        sysid = Some(peer.system);
        began = Some(Instant::now());
        let upload = Upload::new(peer, &job.mission, opts.timing)?;
        events(index, Event::Stage(Stage::Uploading));
        let mut on_up = |p| events(index, Event::Progress(Stage::Uploading, p));
        let (r, n) = link.run(upload, &mut on_up).await;
        retries += n;
        let report = r?;
        let verified = if opts.verify {
            events(index, Event::Stage(Stage::Verifying));
            let mut on_down = |p| events(index, Event::Progress(Stage::Verifying, p));
            let (r, n) = link
                .run(Download::new(peer, opts.timing), &mut on_down)
                .await;
            retries += n;
            Some(verify::compare(&job.mission, &r?)?)
        } else {
            None
        };
        Ok(Summary {
            upload: report,
            verified,
        })
    }
    .await;
    (sysid, r, retries, began)
}

/// Upload every job concurrently; one outcome per job, in the same order.
pub async fn upload_all(jobs: Vec<Job>, opts: Options, events: Events) -> Vec<Outcome> {
    let opts = Arc::new(opts);
    let mut handles = Vec::with_capacity(jobs.len());
    for (index, job) in jobs.into_iter().enumerate() {
        let opts = Arc::clone(&opts);
        let events = Arc::clone(&events);
        handles.push(tokio::spawn(async move {
            let (sysid, result, retries, began) = upload_one(index, &job, &opts, &events).await;
            let finished = match &result {
                Ok(s) => Ok(describe(s)),
                Err(e) => Err(e.to_string()),
            };
            events(index, Event::Finished(finished));
            Outcome {
                id: job.id,
                sysid,
                items: job.mission.len(),
                result,
                retries,
                seconds: began.map_or(0.0, |t| t.elapsed().as_secs_f64()),
            }
        }));
    }
    let mut outcomes = Vec::with_capacity(handles.len());
    for h in handles {
        match h.await {
            Ok(o) => outcomes.push(o),
            // A task only fails to join if it panicked, which is a bug: re-raise it.
            Err(e) => std::panic::resume_unwind(e.into_panic()),
        }
    }
    outcomes
}

/// One line for a successful upload.
pub fn describe(s: &Summary) -> String {
    let mut line = match &s.verified {
        None => "uploaded".to_owned(),
        Some(v) if v.home_replaced.is_some() => {
            "uploaded, verified (home replaced by the vehicle's)".to_owned()
        }
        Some(_) => "uploaded, verified".to_owned(),
    };
    for at in &s.upload.reboots {
        line.push_str(&format!(
            "; vehicle rebooted at item {at}; upload restarted"
        ));
    }
    let other = (s.upload.restarts as usize).saturating_sub(s.upload.reboots.len());
    if other > 0 {
        line.push_str(&format!(
            "; restarted {other}x (final ACK lost or upload dropped by the vehicle)"
        ));
    }
    line
}

/// What a download read, the requests it had to repeat, and how long it took from the first
/// request (not counting the wait for the vehicle's heartbeat).
pub struct Downloaded {
    pub items: Vec<MISSION_ITEM_INT_DATA>,
    pub retries: u32,
    pub seconds: f64,
}

/// Read the mission of the vehicle on `url`.
pub async fn download(
    url: &str,
    sysid: Option<u8>,
    opts: &Options,
    on_progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<Downloaded, LinkError> {
    let mut link = Link::open(url, opts.key.as_ref()).await?;
    let peer = link.find_vehicle(sysid, opts.heartbeat_wait).await?;
    let started = std::time::Instant::now();
    let (r, retries) = link
        .run(Download::new(peer, opts.timing), on_progress)
        .await;
    r.map(|items| Downloaded {
        items,
        retries,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Clear the mission of the vehicle on `url`.
pub async fn clear(url: &str, sysid: Option<u8>, opts: &Options) -> Result<u32, LinkError> {
    let mut link = Link::open(url, opts.key.as_ref()).await?;
    let peer = link.find_vehicle(sysid, opts.heartbeat_wait).await?;
    let (r, n) = link
        .run(super::clear::Clear::new(peer, opts.timing), &mut |_| {})
        .await;
    r.map(|()| n)
}
