from setuptools import find_packages, setup

PACKAGE = 'anyteleop_fusion'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools', 'numpy', 'PyYAML'],
    zip_safe=True,
    maintainer='AnyTeleop developers',
    maintainer_email='anyteleop@example.com',
    description='Multi-camera hand detection fusion with self-calibration (no extrinsics needed).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'fusion_node = anyteleop_fusion.fusion_node:main',
        ],
    },
)
