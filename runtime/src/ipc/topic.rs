//! A typed stream: a pub/sub service plus an event service of the same name (pub/sub never wakes
//! anyone, the iceoryx2 0.10 documentation), with deliberately sized QoS (§5) and in-place writes of large
//! payloads (§8.3).

use super::error::{ice, IpcResult};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::service::port_factory::{event as event_factory, publish_subscribe as ps_factory};
use std::fmt::Debug;

/// Event id a notifier of this runtime sends with each sample.
pub const EV_DATA: EventId = EventId::new(1);
/// Event id iceoryx2 emits when a notifier's node died (dead-node detection, the iceoryx2 0.10 documentation).
pub const EV_DEAD: EventId = EventId::new(14);
/// Largest event id used (`event_id_max_value`).
pub const EV_MAX: usize = 15;

/// Payloads for which every bit pattern is a valid value: a loaned shared-memory chunk may be
/// viewed as `&mut T` before it was written, and a writer may fill only the fields it uses.
/// Every type that derives `bytemuck::Pod` (which checks at compile time that it is
/// `#[repr(C)]`, made of plain numbers and arrays of them, with no padding) and iceoryx2's
/// `ZeroCopySend` is one.
pub trait Pod: bytemuck::Pod + ZeroCopySend + Debug {}

impl<T: bytemuck::Pod + ZeroCopySend + Debug> Pod for T {}

/// QoS of one stream, fixed when the service is created (the iceoryx2 0.10 documentation: chunks per publisher =
/// `max_subscribers * (buffer + borrowed) + history + loaned`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub max_publishers: usize,
    pub max_subscribers: usize,
    pub buffer: usize,
    pub borrowed: usize,
    pub history: usize,
    /// Latest-wins: the publisher overwrites the oldest sample and never blocks on a dead or slow
    /// consumer (the iceoryx2 0.10 documentation).
    pub safe_overflow: bool,
}

impl Qos {
    /// Latest-wins data stream from one producer to `consumers` consumers, with one spare
    /// publisher and subscriber slot so a restarted stage never races its dead predecessor.
    pub const fn stream(consumers: usize) -> Qos {
        Qos {
            max_publishers: 2,
            max_subscribers: consumers + 1,
            buffer: 1,
            borrowed: 1,
            history: 0,
            safe_overflow: true,
        }
    }

    /// A slow-changing state stream (e.g. the long-term goal): like [`Qos::stream`] plus a
    /// history of one so a restarted consumer gets the current value.
    pub const fn state(consumers: usize) -> Qos {
        Qos {
            history: 1,
            ..Qos::stream(consumers)
        }
    }

    /// Many-to-one control stream (stage reports): a queue of `depth` per subscriber, still with
    /// safe overflow so a stage never blocks on the scheduler.
    pub const fn fan_in(producers: usize, depth: usize) -> Qos {
        Qos {
            max_publishers: producers,
            max_subscribers: 2,
            buffer: depth,
            borrowed: 1,
            history: 0,
            safe_overflow: true,
        }
    }

    /// Chunks each publisher of this stream preallocates.
    pub const fn chunks(&self) -> usize {
        self.max_subscribers * (self.buffer + self.borrowed) + self.history + 1
    }

    /// Shared memory one publisher of payload `T` preallocates (rough: payload + 64 B header).
    pub const fn bytes<T>(&self) -> u64 {
        (self.chunks() * (std::mem::size_of::<T>() + 64)) as u64
    }
}

fn open_services<T: Pod>(
    node: &Node<ipc::Service>,
    name: &str,
    qos: Qos,
) -> IpcResult<(
    ps_factory::PortFactory<ipc::Service, T, ()>,
    event_factory::PortFactory<ipc::Service>,
)> {
    let sname: ServiceName = name.try_into().map_err(ice(format!("service name {name}")))?;
    let ps = node
        .service_builder(&sname)
        .publish_subscribe::<T>()
        .max_publishers(qos.max_publishers)
        .max_subscribers(qos.max_subscribers)
        .subscriber_max_buffer_size(qos.buffer)
        .subscriber_max_borrowed_samples(qos.borrowed)
        .history_size(qos.history)
        .enable_safe_overflow(qos.safe_overflow)
        .open_or_create()
        .map_err(ice(format!("open pub/sub service {name}")))?;
    let ev = node
        .service_builder(&sname)
        .event()
        .event_id_max_value(EV_MAX)
        .max_notifiers(qos.max_publishers + 1)
        .max_listeners(qos.max_subscribers + 1)
        .notifier_dead_event(EV_DEAD)
        .open_or_create()
        .map_err(ice(format!("open event service {name}")))?;
    Ok((ps, ev))
}

/// The producing end of a stream.
pub struct Sender<T: Pod> {
    name: String,
    service: ps_factory::PortFactory<ipc::Service, T, ()>,
    event: event_factory::PortFactory<ipc::Service>,
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
}

impl<T: Pod> Sender<T> {
    /// Opens (or creates) the stream and its publisher and notifier.
    pub fn create(node: &Node<ipc::Service>, name: &str, qos: Qos) -> IpcResult<Self> {
        let (service, event) = open_services::<T>(node, name, qos)?;
        let publisher = service
            .publisher_builder()
            .max_loaned_samples(1)
            .create()
            .map_err(ice(format!("create publisher {name}")))?;
        let notifier = event
            .notifier_builder()
            .default_event_id(EV_DATA)
            .create()
            .map_err(ice(format!("create notifier {name}")))?;
        Ok(Sender {
            name: name.to_string(),
            service,
            event,
            publisher,
            notifier,
        })
    }

    /// Whether at least `n` subscribers AND `n` listeners are attached (the iceoryx2 0.10 documentation item 3:
    /// counting only subscribers loses the first notification).
    pub fn has_consumers(&self, n: usize) -> bool {
        self.service.dynamic_config().number_of_subscribers() >= n
            && self.event.dynamic_config().number_of_listeners() >= n
    }

    /// Loans a chunk, lets `fill` write the payload in place (never on the stack), sends it and
    /// notifies. When `fill` fails nothing is sent and its error is returned.
    pub fn publish_with<R, E>(&self, fill: impl FnOnce(&mut T) -> Result<R, E>) -> IpcResult<Result<R, E>> {
        let mut sample = self
            .publisher
            .loan_uninit()
            .map_err(ice(format!("loan on {}", self.name)))?;
        // SAFETY: T: Pod, so any bytes of the mapped chunk form a valid T (see `Pod`).
        let payload: &mut T = unsafe { &mut *sample.payload_mut().as_mut_ptr() };
        let r = match fill(payload) {
            Ok(r) => r,
            Err(e) => return Ok(Err(e)),
        };
        // SAFETY: as above; every bit pattern is a valid T.
        let sample = unsafe { sample.assume_init() };
        sample.send().map_err(ice(format!("send on {}", self.name)))?;
        self.notify();
        Ok(Ok(r))
    }

    /// Loans a chunk for in-place writing; [`Loan::send`] publishes it, dropping it discards it.
    pub fn loan(&self) -> IpcResult<Loan<'_, T>> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(ice(format!("loan on {}", self.name)))?;
        Ok(Loan { sender: self, sample })
    }

    /// Sends a small `Copy` value.
    pub fn send_copy(&self, value: T) -> IpcResult<()>
    where
        T: Copy,
    {
        self.publisher
            .send_copy(value)
            .map_err(ice(format!("send on {}", self.name)))?;
        self.notify();
        Ok(())
    }

    fn notify(&self) {
        // A late notify still delivers (the iceoryx2 0.10 documentation): never fail on it.
        let _ = self.notifier.notify();
    }

    /// Establishes pending connections now (call once after start-up).
    pub fn update_connections(&self) -> IpcResult<()> {
        self.publisher
            .update_connections()
            .map_err(ice(format!("update connections on {}", self.name)))?;
        self.notifier
            .update_connections()
            .map_err(ice(format!("update notifier connections on {}", self.name)))
    }
}

/// A loaned, not yet sent chunk of a [`Sender`].
pub struct Loan<'a, T: Pod> {
    sender: &'a Sender<T>,
    sample: iceoryx2::sample_mut_uninit::SampleMutUninit<ipc::Service, std::mem::MaybeUninit<T>, ()>,
}

impl<T: Pod> Loan<'_, T> {
    /// The payload, to be written in place.
    pub fn payload_mut(&mut self) -> &mut T {
        // SAFETY: T: Pod, so any bytes of the mapped chunk form a valid T (see `Pod`).
        unsafe { &mut *self.sample.payload_mut().as_mut_ptr() }
    }

    /// Sends the chunk and notifies the consumers.
    pub fn send(self) -> IpcResult<()> {
        // SAFETY: T: Pod; every bit pattern is a valid T.
        let sample = unsafe { self.sample.assume_init() };
        sample
            .send()
            .map_err(ice(format!("send on {}", self.sender.name)))?;
        self.sender.notify();
        Ok(())
    }
}

/// The consuming end of a stream; keeps the latest sample (zero-copy) until a newer one arrives,
/// which gives "reuse last output" for free.
pub struct Receiver<T: Pod> {
    name: String,
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: std::rc::Rc<Listener<ipc::Service>>,
    last: Option<Sample<ipc::Service, T, ()>>,
}

impl<T: Pod> Receiver<T> {
    /// Opens (or creates) the stream and its subscriber and listener.
    pub fn create(node: &Node<ipc::Service>, name: &str, qos: Qos) -> IpcResult<Self> {
        let (service, event) = open_services::<T>(node, name, qos)?;
        let subscriber = service
            .subscriber_builder()
            .create()
            .map_err(ice(format!("create subscriber {name}")))?;
        let listener = event
            .listener_builder()
            .create()
            .map_err(ice(format!("create listener {name}")))?;
        Ok(Receiver {
            name: name.to_string(),
            subscriber,
            listener: std::rc::Rc::new(listener),
            last: None,
        })
    }

    /// The listener, to attach to the process's WaitSet (a shared handle, so the WaitSet guard
    /// does not borrow the receiver).
    pub fn listener(&self) -> std::rc::Rc<Listener<ipc::Service>> {
        self.listener.clone()
    }

    /// Drains pending events (a reported listener MUST be drained, or the WaitSet spins); returns
    /// whether a dead-notifier event was among them.
    pub fn drain_events(&self) -> IpcResult<bool> {
        let mut dead = false;
        self.listener
            .try_wait(|a| dead |= a.id == EV_DEAD)
            .map_err(ice(format!("listener wait on {}", self.name)))?;
        Ok(dead)
    }

    /// Takes the newest available sample, releasing the previous one; returns whether a new
    /// sample arrived.
    pub fn refresh(&mut self) -> IpcResult<bool> {
        let mut got = false;
        while self
            .subscriber
            .has_samples()
            .map_err(ice(format!("has_samples on {}", self.name)))?
        {
            self.last = None;
            self.last = self
                .subscriber
                .receive()
                .map_err(ice(format!("receive on {}", self.name)))?;
            got |= self.last.is_some();
        }
        Ok(got)
    }

    /// The latest sample received (possibly an old one).
    pub fn latest(&self) -> Option<&T> {
        self.last.as_ref().map(|s| s.payload())
    }

    /// Forgets the held sample (e.g. at an episode reset).
    pub fn clear(&mut self) {
        self.last = None;
    }

    /// Calls `f` on every queued sample in order (for queued control streams).
    pub fn for_each(&self, mut f: impl FnMut(&T)) -> IpcResult<()> {
        while let Some(s) = self
            .subscriber
            .receive()
            .map_err(ice(format!("receive on {}", self.name)))?
        {
            f(s.payload());
        }
        Ok(())
    }
}

/// A passive consumer of a stream (the recorder): a subscriber without a listener, so it is
/// never woken and never counts as one of the consumers a producer waits for at start-up
/// ([`Sender::has_consumers`] requires a listener per consumer). Opens the stream with one
/// subscriber slot more than `qos` so it never takes a restarted stage's spare slot.
pub struct Tap<T: Pod> {
    name: String,
    subscriber: Subscriber<ipc::Service, T, ()>,
}

impl<T: Pod> Tap<T> {
    pub fn create(node: &Node<ipc::Service>, name: &str, qos: Qos) -> IpcResult<Self> {
        let qos = Qos {
            max_subscribers: qos.max_subscribers + 1,
            ..qos
        };
        let (service, _event) = open_services::<T>(node, name, qos)?;
        let subscriber = service
            .subscriber_builder()
            .create()
            .map_err(ice(format!("create recording subscriber {name}")))?;
        Ok(Tap {
            name: name.to_string(),
            subscriber,
        })
    }

    /// Calls `f` on the newest sample if one arrived since the last call (older queued ones are
    /// skipped) and releases it at once; returns whether there was one.
    pub fn with_new(&mut self, f: impl FnOnce(&T)) -> IpcResult<bool> {
        let mut newest: Option<Sample<ipc::Service, T, ()>> = None;
        while self
            .subscriber
            .has_samples()
            .map_err(ice(format!("has_samples on {}", self.name)))?
        {
            // One borrowed sample per subscriber: release the older one before the next.
            drop(newest.take());
            match self
                .subscriber
                .receive()
                .map_err(ice(format!("receive on {}", self.name)))?
            {
                Some(s) => newest = Some(s),
                None => break,
            }
        }
        Ok(match newest {
            Some(s) => {
                f(s.payload());
                true
            }
            None => false,
        })
    }
}
