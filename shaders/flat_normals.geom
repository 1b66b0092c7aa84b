#version 330 core
// Triangles passed through with each face's own normal (flat shading of a smooth mesh), after mesh_gs.vert.
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;

in vec3 vs_position_world[];
in vec3 vs_normal_world[];   // the mesh's smooth normals: replaced by the face's
in vec3 vs_color[];

out vec3 v_position_world;
out vec3 v_normal_world;
out vec3 v_color;

void main() {
    vec3 face = normalize(cross(vs_position_world[1] - vs_position_world[0],
                                vs_position_world[2] - vs_position_world[0]));
    for (int i = 0; i < 3; i++) {
        gl_Position = gl_in[i].gl_Position;
        v_position_world = vs_position_world[i];
        v_normal_world = face;
        v_color = vs_color[i];
        gl_PrimitiveID = gl_PrimitiveIDIn;
        EmitVertex();
    }
    EndPrimitive();
}
