"""TSDF volumes of scans (fused from RGB-D frames or computed from a mesh or point cloud),
patch extraction, and Harris 3D keypoints."""
