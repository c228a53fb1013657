from setuptools import find_packages, setup

PACKAGE = 'anyteleop_core'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='AnyTeleop developers',
    maintainer_email='anyteleop@example.com',
    description='Pure ground of AnyTeleop: hand conventions, transforms, config reader, robots, scenes, bag I/O.',
    license='Apache-2.0',
)
