// Viewport shaders: round point splats, lines, and the composite of the offscreen image into egui's pass.

struct Frame {
    view_proj: mat4x4<f32>,
    viewport_px: vec2<f32>,
    point_size_px: f32,
    _pad: f32,
    eye: vec3<f32>,
    _pad_eye: f32,
};

@group(0) @binding(0) var<uniform> frame: Frame;

struct PointOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec4<f32>,
    @location(1) corner: vec2<f32>,
    @location(2) @interpolate(flat) id: u32,
};

struct Targets {
    @location(0) colour: vec4<f32>,
    @location(1) id: u32,
};

@vertex
fn vs_points(
    @builtin(vertex_index) vertex: u32,
    @builtin(instance_index) instance: u32,
    @location(0) position: vec3<f32>,
    @location(1) colour: vec4<f32>,
) -> PointOut {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let corner = corners[vertex];
    var out: PointOut;
    var clip = frame.view_proj * vec4<f32>(position, 1.0);
    // A splat of point_size_px pixels across, whatever the depth.
    let offset = corner * frame.point_size_px / frame.viewport_px * clip.w;
    clip = vec4<f32>(clip.xy + offset, clip.zw);
    if colour.a == 0.0 {
        // Hidden points fall outside the clip volume.
        clip = vec4<f32>(2.0, 2.0, 2.0, 1.0);
    }
    out.clip = clip;
    out.colour = colour;
    out.corner = corner;
    out.id = instance + 1u;
    return out;
}

@fragment
fn fs_points(in: PointOut) -> Targets {
    let r2 = dot(in.corner, in.corner);
    if r2 > 1.0 {
        discard;
    }
    var out: Targets;
    // A slight darkening towards the rim reads as a little sphere.
    out.colour = vec4<f32>(in.colour.rgb * (1.0 - 0.25 * r2), 1.0);
    out.id = in.id;
    return out;
}

struct LineOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec4<f32>,
};

@vertex
fn vs_lines(@location(0) position: vec3<f32>, @location(1) colour: vec4<f32>) -> LineOut {
    var out: LineOut;
    out.clip = frame.view_proj * vec4<f32>(position, 1.0);
    out.colour = colour;
    return out;
}

@fragment
fn fs_lines(in: LineOut) -> Targets {
    var out: Targets;
    out.colour = in.colour;
    out.id = 0u;
    return out;
}

// Composite: a full-viewport triangle that copies the offscreen image pixel for pixel, shaded by
// eye-dome lighting when it is on.
@group(0) @binding(0) var image: texture_2d<f32>;
@group(0) @binding(1) var depth_image: texture_depth_2d;

struct Composite {
    near_far_m: vec2<f32>,
    radius_px: f32,
    strength: f32,
    enabled: u32,
};
@group(0) @binding(2) var<uniform> composite: Composite;

struct CompositeOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_composite(@builtin(vertex_index) vertex: u32) -> CompositeOut {
    let uv = vec2<f32>(f32((vertex << 1u) & 2u), f32(vertex & 2u));
    var out: CompositeOut;
    out.clip = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
    out.uv = uv;
    return out;
}

// log2 of the linear depth at a pixel (metres), or 0 for the background and outside the image.
fn log_depth(px: vec2<i32>) -> f32 {
    let size = vec2<i32>(textureDimensions(depth_image));
    if (any(px < vec2<i32>(0)) || any(px >= size)) {
        return 0.0;
    }
    let d = textureLoad(depth_image, px, 0);
    if (d >= 1.0) {
        return 0.0;
    }
    let near = composite.near_far_m.x;
    let far = composite.near_far_m.y;
    let z = near * far / (far - d * (far - near));
    // Offset so that every real depth is positive and 0 can mean "nothing there".
    return log2(z) + 64.0;
}

// Eye-dome shading factor at a pixel: 1 where no neighbour is nearer.
fn eye_dome(px: vec2<i32>) -> f32 {
    let centre = log_depth(px);
    if (centre == 0.0) {
        return 1.0;
    }
    var response = 0.0;
    let r = composite.radius_px;
    for (var k = 0; k < 8; k = k + 1) {
        let a = f32(k) * 0.78539816;
        let offset = vec2<i32>(round(vec2<f32>(cos(a), sin(a)) * r));
        let n = log_depth(px + offset);
        if (n != 0.0) {
            response = response + max(0.0, centre - n);
        }
    }
    return exp(-response / 8.0 * 300.0 * composite.strength);
}

fn load_pixel(uv: vec2<f32>) -> vec4<f32> {
    let size = vec2<f32>(textureDimensions(image));
    let px = vec2<i32>(clamp(uv * size, vec2<f32>(0.0), size - vec2<f32>(1.0)));
    let c = textureLoad(image, px, 0);
    if (composite.enabled == 0u) {
        return c;
    }
    return vec4<f32>(c.rgb * eye_dome(px), c.a);
}

@fragment
fn fs_composite_gamma(in: CompositeOut) -> @location(0) vec4<f32> {
    return load_pixel(in.uv);
}

fn linear_from_gamma(c: vec3<f32>) -> vec3<f32> {
    let cutoff = c < vec3<f32>(0.04045);
    let lower = c / vec3<f32>(12.92);
    let higher = pow((c + vec3<f32>(0.055)) / vec3<f32>(1.055), vec3<f32>(2.4));
    return select(higher, lower, cutoff);
}

@fragment
fn fs_composite_linear(in: CompositeOut) -> @location(0) vec4<f32> {
    let c = load_pixel(in.uv);
    return vec4<f32>(linear_from_gamma(c.rgb), c.a);
}

// Meshes: a key light from above and in front, a dimmer fill from the other side and a little
// ambient, both faces lit, so that a dark surface still shows its form, and a highlight of the
// key light towards the eye (Blinn-Phong), so that curved surfaces read as the hand's moulded
// shell.
struct MeshOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec4<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) world: vec3<f32>,
};

@vertex
fn vs_mesh(
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec4<f32>,
) -> MeshOut {
    var out: MeshOut;
    out.clip = frame.view_proj * vec4<f32>(position, 1.0);
    out.colour = colour;
    out.normal = normal;
    out.world = position;
    return out;
}

@fragment
fn fs_mesh(in: MeshOut) -> Targets {
    let n = normalize(in.normal);
    let key = normalize(vec3<f32>(0.35, 1.0, 0.55));
    let fill = normalize(vec3<f32>(-0.6, 0.25, -0.45));
    let lit = 0.22 + 0.95 * abs(dot(n, key)) + 0.38 * abs(dot(n, fill));
    let v = normalize(frame.eye - in.world);
    let facing = select(-n, n, dot(n, v) >= 0.0);
    let h = normalize(key + v);
    let highlight = 0.28 * pow(max(dot(facing, h), 0.0), 48.0);
    var out: Targets;
    out.colour = vec4<f32>(in.colour.rgb * lit + vec3<f32>(highlight), in.colour.a);
    out.id = 0u;
    return out;
}
