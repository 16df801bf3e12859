//! The one place where GPU textures and buffers are copied back to the CPU.
//!
//! Rows of a texture→buffer copy are padded to `COPY_BYTES_PER_ROW_ALIGNMENT` (256 bytes); the
//! padding is stripped here, row by row, from the mapped range (never cast in place).

use crate::error::{Error, Result};
use crate::gpu::Gpu;

/// Bytes per row of a texture copy, padded to wgpu's 256-byte alignment.
pub(crate) fn padded_bytes_per_row(width: u32, bytes_per_pixel: u32) -> u32 {
    let unpadded = width * bytes_per_pixel;
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    unpadded.div_ceil(align) * align
}

/// Bytes per pixel of the formats relocbench reads back.
pub(crate) fn bytes_per_pixel(format: wgpu::TextureFormat) -> u32 {
    format.block_copy_size(None).expect("colour formats only")
}

/// Encodes the copy of the whole 2D texture `tex` into `buffer` at byte `offset`, its rows
/// `padded` bytes apart ([`padded_bytes_per_row`]).
pub(crate) fn encode_texture_copy(
    encoder: &mut wgpu::CommandEncoder,
    tex: &wgpu::Texture,
    buffer: &wgpu::Buffer,
    offset: u64,
    padded: u32,
) {
    encoder.copy_texture_to_buffer(
        tex.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset,
                bytes_per_row: Some(padded),
                rows_per_image: Some(tex.height()),
            },
        },
        wgpu::Extent3d { width: tex.width(), height: tex.height(), depth_or_array_layers: 1 },
    );
}

struct Pending {
    buffer: wgpu::Buffer,
    width: u32,
    height: u32,
    bpp: u32,
}

/// Copies whole 2D textures back, all in one submission. Returns tightly packed rows per texture.
pub(crate) fn read_textures(gpu: &Gpu, textures: &[&wgpu::Texture]) -> Result<Vec<Vec<u8>>> {
    let mut encoder = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("relocbench::readback") });
    let pending: Vec<Pending> = textures
        .iter()
        .map(|tex| {
            let (width, height) = (tex.width(), tex.height());
            let bpp = bytes_per_pixel(tex.format());
            let padded = padded_bytes_per_row(width, bpp);
            let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("relocbench::readback::staging"),
                size: padded as u64 * height as u64,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            encode_texture_copy(&mut encoder, tex, &buffer, 0, padded);
            Pending { buffer, width, height, bpp }
        })
        .collect();
    gpu.queue.submit([encoder.finish()]);
    let buffers: Vec<&wgpu::Buffer> = pending.iter().map(|p| &p.buffer).collect();
    map_all(gpu, &buffers)?;
    pending
        .iter()
        .map(|p| {
            let padded = padded_bytes_per_row(p.width, p.bpp) as usize;
            let row = (p.width * p.bpp) as usize;
            let mapped = p.buffer.slice(..).get_mapped_range().map_err(map_range_err)?;
            let mut data = Vec::with_capacity(row * p.height as usize);
            for r in 0..p.height as usize {
                data.extend_from_slice(&mapped[r * padded..r * padded + row]);
            }
            drop(mapped);
            p.buffer.unmap();
            Ok(data)
        })
        .collect()
}

/// Copies `size` bytes from the start of `source` (which needs `COPY_SRC`) back to the CPU.
pub(crate) fn read_buffer(gpu: &Gpu, source: &wgpu::Buffer, size: u64) -> Result<Vec<u8>> {
    let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("relocbench::readback::staging"),
        size,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("relocbench::readback") });
    encoder.copy_buffer_to_buffer(source, 0, &staging, 0, size);
    gpu.queue.submit([encoder.finish()]);
    map_all(gpu, &[&staging])?;
    let data = staging.slice(..).get_mapped_range().map_err(map_range_err)?.to_vec();
    staging.unmap();
    Ok(data)
}

pub(crate) fn map_range_err(e: impl std::fmt::Display) -> Error {
    Error::Gpu(format!("reading a mapped readback buffer: {e}"))
}

/// Maps every buffer for reading and waits (bounded) until all are mapped.
pub(crate) fn map_all(gpu: &Gpu, buffers: &[&wgpu::Buffer]) -> Result<()> {
    map_all_after(gpu, buffers, None)
}

/// [`map_all`] waiting only for `submission` (the one that wrote the buffers) rather than for
/// everything submitted so far, so that later submissions keep the device busy meanwhile.
/// `None`: wait for everything.
pub(crate) fn map_all_after(
    gpu: &Gpu,
    buffers: &[&wgpu::Buffer],
    submission: Option<wgpu::SubmissionIndex>,
) -> Result<()> {
    let (tx, rx) = std::sync::mpsc::channel();
    for (i, b) in buffers.iter().enumerate() {
        let tx = tx.clone();
        b.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send((i, r));
        });
    }
    drop(tx);
    match submission {
        None => gpu.wait()?,
        Some(index) => {
            gpu.device
                .poll(wgpu::PollType::Wait {
                    submission_index: Some(index),
                    timeout: Some(gpu.poll_timeout()),
                })
                .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
        }
    }
    // The callbacks fire inside *some* poll of the device: with several threads sharing it, another
    // thread's poll may still be delivering ours after our wait returned. Block on the channel,
    // polling again now and then, until every buffer reported (bounded by the poll timeout).
    let deadline = std::time::Instant::now() + gpu.poll_timeout();
    for _ in 0..buffers.len() {
        loop {
            match rx.recv_timeout(std::time::Duration::from_millis(5)) {
                Ok((_, Ok(()))) => break,
                Ok((i, Err(e))) => return Err(Error::Gpu(format!("mapping readback buffer {i}: {e}"))),
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(Error::Gpu("a readback mapping was dropped without completing".into()))
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    if std::time::Instant::now() > deadline {
                        return Err(Error::Gpu(
                            "readback buffer was not mapped before the poll timeout".into(),
                        ));
                    }
                    let _ = gpu.device.poll(wgpu::PollType::Poll);
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_padding() {
        assert_eq!(padded_bytes_per_row(540, 4), 2304);
        assert_eq!(padded_bytes_per_row(64, 4), 256);
        assert_eq!(padded_bytes_per_row(1, 4), 256);
        assert_eq!(padded_bytes_per_row(65, 4), 512);
        assert_eq!(padded_bytes_per_row(960, 4), 3840);
    }
}
