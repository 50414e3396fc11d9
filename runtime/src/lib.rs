//! Real-time runtime: messages, iceoryx2 and crossbeam transports, scheduler, supervisor.
