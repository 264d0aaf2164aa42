// Decode the greyscale PNG rasters of POST /range ("raster": "png") to their exact 16-bit levels.
//
// A browser's own image decoder hands a canvas 8 bits per channel, which would merge levels 1..255 with 0
// ("outside the range"); so the PNG is read here: its IDAT chunks are inflated with the browser's
// DecompressionStream (zlib) and the scanline filters undone (PNG spec, section 9). Greyscale (colour type 0),
// 8 or 16 bits, not interlaced: what the service writes.

const SIGNATURE = [137, 80, 78, 71, 13, 10, 26, 10];

function base64Bytes(text) {
  const raw = atob(text);
  const out = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i);
  return out;
}

async function inflate(bytes) {
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

function paeth(a, b, c) {
  const p = a + b - c;
  const pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

// {width, height, levels: Uint16Array (row-major, row 0 first)} of a base64 greyscale PNG.
export async function decodeGreyPng(base64) {
  const bytes = base64Bytes(base64);
  for (let i = 0; i < 8; i++) {
    if (bytes[i] !== SIGNATURE[i]) throw new Error("the raster is not a PNG");
  }
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let pos = 8, width = 0, height = 0, depth = 0;
  const parts = [];
  while (pos + 8 <= bytes.length) {
    const length = view.getUint32(pos);
    const type = String.fromCharCode(...bytes.subarray(pos + 4, pos + 8));
    const data = bytes.subarray(pos + 8, pos + 8 + length);
    if (type === "IHDR") {
      width = view.getUint32(pos + 8);
      height = view.getUint32(pos + 12);
      depth = data[8];
      const colour = data[9], interlace = data[12];
      if (colour !== 0 || interlace !== 0 || (depth !== 8 && depth !== 16)) {
        throw new Error(`unsupported PNG raster (colour type ${colour}, ${depth} bits, interlace ${interlace})`);
      }
    } else if (type === "IDAT") {
      parts.push(data);
    } else if (type === "IEND") {
      break;
    }
    pos += 12 + length;
  }
  const packed = await inflate(new Blob(parts));
  const bpp = depth / 8;
  const stride = width * bpp;
  if (packed.length < height * (stride + 1)) throw new Error("the PNG raster is truncated");
  const rows = new Uint8Array(height * stride);
  for (let r = 0; r < height; r++) {
    const filter = packed[r * (stride + 1)];
    const src = r * (stride + 1) + 1;
    const dst = r * stride;
    for (let i = 0; i < stride; i++) {
      const x = packed[src + i];
      const a = i >= bpp ? rows[dst + i - bpp] : 0;
      const b = r > 0 ? rows[dst - stride + i] : 0;
      const c = r > 0 && i >= bpp ? rows[dst - stride + i - bpp] : 0;
      let v;
      switch (filter) {
        case 0: v = x; break;
        case 1: v = x + a; break;
        case 2: v = x + b; break;
        case 3: v = x + ((a + b) >> 1); break;
        case 4: v = x + paeth(a, b, c); break;
        default: throw new Error(`bad PNG filter type ${filter} in row ${r}`);
      }
      rows[dst + i] = v & 0xff;
    }
  }
  const levels = new Uint16Array(width * height);
  if (depth === 16) {
    for (let i = 0; i < levels.length; i++) levels[i] = (rows[2 * i] << 8) | rows[2 * i + 1];
  } else {
    levels.set(rows);
  }
  return { width, height, levels };
}
