from setuptools import find_packages, setup

PACKAGE = 'anyteleop_web'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    package_data={PACKAGE: ['static/*', 'static/vendor/mediapipe_hands/*']},
    include_package_data=True,
    install_requires=['setuptools', 'numpy', 'PyYAML', 'tornado', 'meshcat', 'u-msgpack-python'],
    zip_safe=True,
    maintainer='AnyTeleop developers',
    maintainer_email='anyteleop@example.com',
    description='meshcat web viewer and status page for remote and collaborative teleoperation.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'web_viewer = anyteleop_web.web_viewer:main',
        ],
    },
)
