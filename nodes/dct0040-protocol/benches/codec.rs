//! Encode/decode throughput of the two per-cycle frames: a set-torques request and a
//! state reply.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use dct0040_protocol::{AxisState, Decoder, DriveState, Reply, Request, StatusBits, MAX_FRAME_LEN};

fn state_reply() -> Reply {
    let axis = AxisState {
        position_counts: -123_456,
        velocity_rad_s: 12.5,
        torque_nm: 0.75,
    };
    Reply::State(DriveState {
        status: StatusBits::ENABLED,
        timestamp_us: 987_654,
        axes: [axis; 3],
    })
}

fn set_torques() -> Request {
    Request::SetTorques {
        torques_nm: [0.5, -0.25, 1.125],
    }
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("codec");
    group.throughput(Throughput::Elements(1));

    let req = set_torques();
    let reply = state_reply();
    let mut buf = [0u8; MAX_FRAME_LEN];

    group.bench_function("encode_set_torques", |b| {
        b.iter(|| black_box(&req).encode(1, 7, black_box(&mut buf)).unwrap())
    });
    group.bench_function("encode_state_reply", |b| {
        b.iter(|| black_box(&reply).encode(1, 7, black_box(&mut buf)).unwrap())
    });

    let req_bytes = req.to_bytes(1, 7).unwrap();
    let reply_bytes = reply.to_bytes(1, 7).unwrap();
    let mut decoder = Decoder::new();

    group.bench_function("decode_set_torques", |b| {
        b.iter(|| {
            let frame = decoder
                .decode(black_box(&req_bytes))
                .next()
                .unwrap()
                .unwrap();
            Request::decode(&frame).unwrap()
        })
    });
    group.bench_function("decode_state_reply", |b| {
        b.iter(|| {
            let frame = decoder
                .decode(black_box(&reply_bytes))
                .next()
                .unwrap()
                .unwrap();
            Reply::decode(&frame).unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
