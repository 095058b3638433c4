/**
 * The web app's computational core: manifest checking, seeded noise, the diffusion schedule and
 * sampler, feature decoding, forward kinematics and BVH reading/writing. Pure TypeScript with no
 * DOM or runtime dependencies, so it runs in the page, in a Web Worker and under vitest alike.
 */
export * from './manifest';
export * from './rng';
export * from './diffusion';
export * from './sampler';
export * from './rotations';
export * from './features';
export * from './fk';
export * from './bvh';
export * from './bvhWriter';
export * from './motion';
export * from './smoothing';
