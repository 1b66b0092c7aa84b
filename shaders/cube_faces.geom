#version 330 core
// A cube map's six faces in one pass: each triangle emitted once per face (gl_Layer), after mesh_gs.vert.
// Into a layered framebuffer of a cube map (face = layer: +x, -x, +y, -y, +z, -z), each face's copy projected by
// that face's 90-degree camera at `centre` (GL's cube map axes: s, t and the major axis of each face), as an
// environment map or an omnidirectional shadow map is made.
layout(triangles) in;
layout(triangle_strip, max_vertices = 18) out;

in vec3 vs_position_world[];
in vec3 vs_color[];

uniform vec3 centre;     // world space: where the cube map is seen from
uniform float near;      // the faces' near and far planes
uniform float far;

out vec3 v_position_world;
out vec3 v_color;

// (s, t, major axis) of direction r on face f, as GL's cube map lookup takes them (GL 4.6, table 8.19).
vec3 face_coords(int f, vec3 r) {
    if (f == 0) return vec3(-r.z, -r.y, r.x);
    if (f == 1) return vec3(r.z, -r.y, -r.x);
    if (f == 2) return vec3(r.x, r.z, r.y);
    if (f == 3) return vec3(r.x, -r.z, -r.y);
    if (f == 4) return vec3(r.x, -r.y, r.z);
    return vec3(-r.x, -r.y, -r.z);
}

void main() {
    for (int f = 0; f < 6; f++) {
        for (int i = 0; i < 3; i++) {
            vec3 q = face_coords(f, vs_position_world[i] - centre);
            // a perspective projection along the major axis: w = its distance, z from near to far
            gl_Position = vec4(q.xy, q.z * (far + near) / (far - near) - 2.0 * far * near / (far - near), q.z);
            gl_Layer = f;
            v_position_world = vs_position_world[i];
            v_color = vs_color[i];
            EmitVertex();
        }
        EndPrimitive();
    }
}
