// Contact sheet: args: out.png, then image paths (jpg/png colour, or depth/instances png); each scaled to 1/3.
use relocbench::{ColorImage, DepthImage, IdImage, Image};
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = &args[0];
    let imgs: Vec<ColorImage> = args[1..]
        .iter()
        .map(|p| {
            if p.ends_with("depth.png") {
                relocbench::image::preview::depth(&DepthImage::load_png_mm(p).unwrap())
            } else if p.ends_with("instances.png") {
                relocbench::image::preview::ids(&IdImage::load_png16(p).unwrap())
            } else {
                ColorImage::load(p).unwrap()
            }
        })
        .collect();
    let s = 3;
    let (w, h) = (imgs[0].width / s, imgs[0].height / s);
    let cols = 6.min(imgs.len()) as u32;
    let rows = (imgs.len() as u32).div_ceil(cols);
    let mut sheet = Image::filled(w * cols, h * rows, [0u8, 0, 0, 255]);
    for (i, im) in imgs.iter().enumerate() {
        let (ox, oy) = ((i as u32 % cols) * w, (i as u32 / cols) * h);
        for r in 0..h {
            for c in 0..w {
                *sheet.get_mut(ox + c, oy + r) = *im.get((c * s).min(im.width - 1), (r * s).min(im.height - 1));
            }
        }
    }
    sheet.save_png(out).unwrap();
}
