#version 330 core
// Each point made a square facing the camera, `size` wide in clip space per unit of w, after mesh_gs.vert.
layout(points) in;
layout(triangle_strip, max_vertices = 4) out;

in vec3 vs_color[];
uniform float size;

out vec3 v_color;

void main() {
    vec4 centre = gl_in[0].gl_Position;
    for (int k = 0; k < 4; k++) {            // a strip of two triangles: (-,-) (+,-) (-,+) (+,+)
        vec2 corner = vec2(k % 2 == 0 ? -0.5 : 0.5, k < 2 ? -0.5 : 0.5);
        gl_Position = centre + vec4(corner * size * centre.w, 0.0, 0.0);
        v_color = vs_color[0] * (0.75 + 0.25 * float(k) / 3.0);
        gl_PrimitiveID = gl_PrimitiveIDIn;
        EmitVertex();
    }
}
