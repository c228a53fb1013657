from setuptools import find_packages, setup

PACKAGE = 'anyteleop_detection'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['fastdds/*.xml', 'synthetic/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='AnyTeleop developers',
    maintainer_email='anyteleop@example.com',
    description='Camera drivers, the synthetic operator and MediaPipe hand detection with wrist pose estimation.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'camera_driver = anyteleop_detection.camera_driver_node:main',
            'hand_detector = anyteleop_detection.hand_detector_node:main',
            'synthetic_camera = anyteleop_detection.synthetic.node:main',
        ],
    },
)
