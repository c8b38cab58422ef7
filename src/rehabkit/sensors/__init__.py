"""Models of what a device reads: the platform's MPU-6050 IMU (:mod:`rehabkit.sensors.imu`)."""

from rehabkit.sensors.imu import IMU_BOUNDS, MPU6050_DATASHEET, ImuCounts, Mpu6050

__all__ = ["Mpu6050", "ImuCounts", "MPU6050_DATASHEET", "IMU_BOUNDS"]
